"""Ctrl-C handling that CPython alone gets wrong (polyshear.interrupts)."""

import signal
import sys
import time

import pytest

from polyshear import interrupts


def test_a_ctrl_c_inside_an_llvm_callback_is_sent_again_rather_than_dropped(monkeypatch):
    # raised there, the KeyboardInterrupt would be printed by ctypes and lost
    sent = []
    monkeypatch.setattr(interrupts.os, "kill", lambda pid, sig: sent.append(sig))
    monkeypatch.setattr(interrupts, "RETRY_SECONDS", 0.0)

    def _raw_object_cache_notify():  # the name llvmlite's callback has
        interrupts._raise_or_retry(signal.SIGINT, sys._getframe())

    _raw_object_cache_notify()
    deadline = time.monotonic() + 5
    while not sent and time.monotonic() < deadline:
        time.sleep(0.01)
    assert sent == [signal.SIGINT]


def test_a_ctrl_c_elsewhere_is_a_keyboard_interrupt(monkeypatch):
    monkeypatch.setattr(interrupts.os, "kill", lambda pid, sig: pytest.fail("sent again"))
    with pytest.raises(KeyboardInterrupt):
        interrupts._raise_or_retry(signal.SIGINT, sys._getframe())
