"""Ctrl-C where stopping at once would be worse than stopping a moment later."""

from __future__ import annotations

import contextlib
import signal
import threading


@contextlib.contextmanager
def held():
    """Inside, a Ctrl-C (SIGINT) is noted and dropped instead of raised: for the steps after
    a finished file is in place, which leave it complete either way (a KeyboardInterrupt
    there would report an interrupted run that is not). Outside the main thread, where no
    KeyboardInterrupt is delivered, it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: None)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def ignored_from_now() -> None:
    """Ignore Ctrl-C for the rest of the process: called once the command's work is done.
    Python restores the default SIGINT action while it tears itself down, so a Ctrl-C then
    would kill the process by the signal (status -2, no message) after a successful run."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
