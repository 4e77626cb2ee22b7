"""SIGINT and SIGTERM during an FMI call: held until the call returns.

pythonfmu runs a slave's Python code in the host's interpreter (see
/work/shared/reference/fmi-notes.md). A KeyboardInterrupt that a signal handler
raises while an FMU computes is raised *inside* the FMU, which pythonfmu answers
with fmi2Fatal: the run would end as an FMU failure, and the instance could not be
freed. So while :func:`master.simulate` runs (in the main thread, where signal
handlers run), SIGINT and SIGTERM go to :func:`_hold`: during an FMI call it only
notes the signal, and the handler that was installed before runs as soon as the
call returns (:func:`fmi_call`), in the master's own code.
"""
from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager

HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_calls_under_way = 0        # FMI calls entered and not yet returned (an FMU may call back into the host)
_noted: list[int] = []      # signals that arrived during an FMI call
_previous: dict = {}        # signal -> the handler installed before holding_signals()


@contextmanager
def holding_signals():
    """While active, a SIGINT/SIGTERM that arrives during an FMI call waits for the call to return."""
    if _previous or threading.current_thread() is not threading.main_thread():
        yield  # already holding (a nested run), or not the main thread: its signals are not ours to handle
        return
    for signum in HELD_SIGNALS:
        _previous[signum] = signal.signal(signum, _hold)
    try:
        yield
    finally:
        for signum, handler in _previous.items():
            signal.signal(signum, handler)
        _previous.clear()
        _noted.clear()


def _hold(signum, frame):
    if _calls_under_way:
        _noted.append(signum)
        return
    _deliver(signum, frame)


def _deliver(signum, frame):
    """Do what the signal would have done without the master."""
    handler = _previous.get(signum, signal.SIG_DFL)
    if callable(handler):
        handler(signum, frame)
    elif handler == signal.SIG_DFL:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


def fmi_call(method, *args):
    """``method(*args)``, an FMI call: a signal arriving meanwhile is delivered when it returns."""
    global _calls_under_way
    _calls_under_way += 1
    try:
        return method(*args)
    finally:
        _calls_under_way -= 1
        if _noted and not _calls_under_way:
            _deliver_noted()


class _Deferred:
    """``with deferred:`` a block that a signal must not cut in two (bookkeeping that is all or
    nothing), held as an FMI call is. (A class, not a generator context manager: it is entered
    at every step: 0.2 us against 0.9 us, measured.)"""

    def __enter__(self):
        global _calls_under_way
        _calls_under_way += 1

    def __exit__(self, *exc):
        global _calls_under_way
        _calls_under_way -= 1
        if _noted and not _calls_under_way:
            _deliver_noted()
        return False


deferred = _Deferred()


def _deliver_noted():
    signum = _noted[0]
    _noted.clear()
    _deliver(signum, None)
