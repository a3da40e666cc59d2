"""Ctrl-C across ctypes callbacks (eme_cosim/interrupts.py): recorded where it arrives,
raised in the main thread once the FMI call has returned."""

import os
import signal
import threading

import pytest

from eme_cosim import interrupts


@pytest.fixture(autouse=True)
def nothing_pending():
    interrupts.PENDING.clear()
    yield
    interrupts.PENDING.clear()


def test_a_keyboard_interrupt_in_a_callback_is_recorded_and_raised_once_after_the_call():
    @interrupts.callback
    def logger(message):
        raise KeyboardInterrupt

    assert logger("text") is None               # ctypes would have swallowed it
    assert interrupts.PENDING.is_set()
    with pytest.raises(KeyboardInterrupt):
        interrupts.raise_pending()
    interrupts.raise_pending()                  # raised once: the next call goes on


def test_a_callback_returns_what_its_function_returns():
    assert interrupts.callback(lambda a, b: a + b)(2, 3) == 5
    assert not interrupts.PENDING.is_set()


def test_other_threads_leave_the_interrupt_to_the_main_thread():
    interrupts.PENDING.set()
    raised = []

    def worker():
        try:
            interrupts.raise_pending()
        except KeyboardInterrupt:
            raised.append(True)

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert raised == [] and interrupts.PENDING.is_set()
    with pytest.raises(KeyboardInterrupt):
        interrupts.raise_pending()


def test_sigint_while_recorded_raises_and_stays_recorded_then_the_handler_is_restored():
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with interrupts.recorded():
            assert signal.getsignal(signal.SIGINT) is not before
            try:
                os.kill(os.getpid(), signal.SIGINT)
                for _ in range(10_000_000):      # the handler runs at the next bytecode
                    pass
            except KeyboardInterrupt:
                # what a ctypes callback would swallow: the record stays for raise_pending
                assert interrupts.PENDING.is_set()
            interrupts.raise_pending()
    assert signal.getsignal(signal.SIGINT) is before
    assert not interrupts.PENDING.is_set()


def test_recorded_leaves_a_handler_someone_else_installed_alone():
    def mine(signum, frame):
        pass

    previous = signal.signal(signal.SIGINT, mine)
    try:
        with interrupts.recorded():
            assert signal.getsignal(signal.SIGINT) is mine
    finally:
        signal.signal(signal.SIGINT, previous)


def test_cleanup_while_the_recorded_interrupt_propagates_is_not_cut_short():
    """Ctrl-C in plain Python code (recorded by the handler, raised by it too) propagates
    through ``finally: a.close(); b.close()``: FmuRunner.close calls raise_pending, which
    must not raise that interrupt a second time and so skip ``b.close()`` (an FMU instance
    and its extracted folder left behind)."""
    closed = []

    def close(name):
        interrupts.raise_pending()              # what FmuRunner.close does last
        closed.append(name)

    interrupts.PENDING.set()                    # what _record_and_raise sets ...
    with pytest.raises(KeyboardInterrupt):
        try:
            raise KeyboardInterrupt             # ... before it raises
        finally:
            close("plant")
            close("driver")
    assert closed == ["plant", "driver"] and not interrupts.PENDING.is_set()
