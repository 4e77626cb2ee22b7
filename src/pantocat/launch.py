"""The ``pantocat`` script: signal handling first, then the command line.

Importing the command line (numpy, scipy, numba, pandas, the models) takes a second
or more; a Ctrl-C meanwhile must end as one anywhere else does (one line, exit
130), so the handlers are installed before those imports. Once the command is over,
what remains is removing temporary folders at exit (atexit); a signal then would
leave them behind, so signals are ignored from there on.
"""
import sys

from .interrupts import exit_status, handling_signals, received


def main(argv=None) -> int:
    """The process's entry point (it leaves SIGINT and SIGTERM ignored: call it once, then exit)."""
    with handling_signals(ignore_after=True):
        try:
            from .cli import main as command_line
        except BaseException as err:
            interrupt = err if isinstance(err, KeyboardInterrupt) else received()
            if interrupt is None:
                raise
            print(f"pantocat: {interrupt or 'interrupted'} while starting up", file=sys.stderr)
            return exit_status(interrupt)
        return command_line(argv)
