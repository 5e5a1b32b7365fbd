"""Hold Ctrl-C and SIGTERM back while an epoch's results are committed, then deliver them.

An epoch ends by writing its progress row, taking its restore point and saving latest.pt. A Ctrl-C
between those steps would leave a run directory whose log is an epoch ahead of its checkpoint, or
stop a TensorBoard flush halfway; delivered after them, it finds the epoch either committed or not.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM held back; a signal that came meanwhile is handled after it.

    Only the main thread can install signal handlers; elsewhere the block runs unprotected.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = {
        signum: signal.signal(signum, lambda signum, _: received.append(signum)) for signum in SIGNALS
    }
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(received):  # each signal once, in arrival order
            if callable(previous[signum]):
                previous[signum](signum, None)  # Python's SIGINT handler, or the CLI's SIGTERM one, raise
            elif previous[signum] == signal.SIG_DFL:
                os.kill(os.getpid(), signum)  # the default action (SIGTERM: terminate) as if it came now
