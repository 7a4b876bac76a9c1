"""Ctrl-C where stopping at once would be worse than stopping a moment later."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

# LLVM calls these back through ctypes while Numba loads or compiles a kernel; an exception
# raised in a ctypes callback is printed and dropped, so a Ctrl-C landing there was lost
_CALLBACKS = ("_raw_object_cache_notify", "_raw_object_cache_getbuffer")
RETRY_SECONDS = 0.05


def _in_callback(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_name in _CALLBACKS:
            return True
        frame = frame.f_back
    return False


def _raise_or_retry(signum, frame):
    """KeyboardInterrupt, as Python's default, except inside an LLVM callback: there the
    signal is sent again a moment later, when the callback has returned."""
    if _in_callback(frame):
        timer = threading.Timer(RETRY_SECONDS, os.kill, (os.getpid(), signal.SIGINT))
        timer.daemon = True
        timer.start()
        return
    raise KeyboardInterrupt


def exit_interrupted() -> None:
    """Leave with status 130 after a handled Ctrl-C. A KeyboardInterrupt that crossed an
    import can leave CPython set to end the process by SIGINT (status -2) whatever status is
    asked; the command's own clean-up has run by now, so the teardown is skipped."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(130)


def install() -> None:
    """Ctrl-C as a KeyboardInterrupt that a kernel's loading cannot swallow (main thread only)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _raise_or_retry)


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
