"""basekit.interrupt.interrupts_held: a stop that lands inside the block is delivered, once, as the block ends."""

import os
import signal
import threading

import pytest

from basekit.interrupt import interrupts_held


class Stop(Exception):
    pass


@pytest.fixture
def stop_handler():
    def raise_stop(signum, frame):
        raise Stop(signum)

    before = {s: signal.signal(s, raise_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in before.items():
        signal.signal(s, h)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_inside_the_block_waits_for_its_end(stop_handler, sig):
    finished = False
    with pytest.raises(Stop) as stopped:
        with interrupts_held():
            os.kill(os.getpid(), sig)
            os.kill(os.getpid(), sig)  # a second stop while held is the same stop
            finished = True  # the block runs to its end
    assert finished and stopped.value.args == (sig,)


def test_the_handlers_are_back_and_nothing_is_delivered_without_a_stop(stop_handler):
    before = signal.getsignal(signal.SIGTERM)
    with interrupts_held():
        pass
    assert signal.getsignal(signal.SIGTERM) is before


def test_outside_the_main_thread_the_block_just_runs():
    ran = []

    def work():
        with interrupts_held():
            ran.append(True)

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert ran == [True]
