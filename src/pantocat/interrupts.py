"""SIGINT and SIGTERM as one exception, for an orderly stop.

While :func:`handling_signals` is active, the first SIGINT or SIGTERM raises
:class:`Interrupted` (a ``KeyboardInterrupt``, so every ``except KeyboardInterrupt``
that keeps results handles both); the command then marks its summary incomplete,
keeps its rows, removes its temporary files and exits 128 + the signal number
(130, 143). Later signals are ignored: the stop they would ask for is under way,
and a second exception would cut short the writing of what was computed.

Imports nothing heavy: the ``pantocat`` script installs this before it imports
numpy and the models (see :mod:`pantocat.launch`).
"""
from __future__ import annotations

import signal
from contextlib import contextmanager

HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A SIGINT or SIGTERM; ``exit_status`` is 128 + the signal number."""

    def __init__(self, signal_number: int):
        self.signal_number = signal_number
        self.signal_name = signal.Signals(signal_number).name
        self.exit_status = 128 + signal_number
        super().__init__(f"interrupted by {self.signal_name}")


def exit_status(interrupt: KeyboardInterrupt) -> int:
    """130 for Ctrl-C (a plain KeyboardInterrupt too), 143 for SIGTERM."""
    return getattr(interrupt, "exit_status", 128 + signal.SIGINT)


_received: Interrupted | None = None   # the signal turned into Interrupted; later ones are ignored
_depth = 0                             # nesting of handling_signals (the launcher, then cli.main)


def _raise_interrupted(signum, frame):
    global _received
    if _received is not None:
        return
    _received = Interrupted(signum)
    raise _received


def received() -> Interrupted | None:
    """The interrupt under way, if any. C code that an exception passes through may turn it
    into another one (numpy's import answers a KeyboardInterrupt with ImportError): an
    exception raised while an interrupt is under way is that interrupt."""
    return _received


@contextmanager
def handling_signals(*, ignore_after: bool = False):
    """SIGINT/SIGTERM raise :class:`Interrupted` (the first one only) while active; afterwards
    the handlers from before are back, or with ``ignore_after`` the signals are ignored."""
    global _depth, _received
    previous = None
    if _depth == 0:
        try:
            previous = {signum: signal.signal(signum, _raise_interrupted) for signum in HANDLED_SIGNALS}
        except ValueError:  # not the main thread: signals are not this thread's to handle
            previous = None
        _received = None
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if previous is not None:
            for signum, handler in previous.items():
                signal.signal(signum, signal.SIG_IGN if ignore_after else handler)
