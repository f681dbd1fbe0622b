"""SIGINT and SIGTERM inside a command: raise before anything is finished, ask the loops to stop after.

Real signals to this process (os.kill), so the handlers that run are the ones
a terminal or a batch system triggers.
"""

from __future__ import annotations

import os
import signal

import pytest

from modelgen.process import interrupt


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_before_anything_is_finished_interrupts_at_once(signum):
    with interrupt.handling():
        with pytest.raises(interrupt.Interrupted) as info:
            os.kill(os.getpid(), signum)  # the Python handler runs right after os.kill returns
    assert info.value.signum == signum and isinstance(info.value, KeyboardInterrupt)
    assert interrupt.exit_code(signum) == 128 + signum


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_after_keep_the_first_signal_asks_to_stop_and_the_second_interrupts(signum):
    with interrupt.handling():
        interrupt.keep()
        assert interrupt.reason() is None
        os.kill(os.getpid(), signum)
        assert interrupt.requested() == signum
        assert interrupt.reason() == f"interrupted by {signal.Signals(signum).name}"
        with pytest.raises(interrupt.Interrupted):
            os.kill(os.getpid(), signum)


def test_handlers_are_restored_and_the_state_reset():
    before = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    with interrupt.handling():
        interrupt.keep()
        os.kill(os.getpid(), signal.SIGTERM)
        assert interrupt.reason() is not None
    assert {s: signal.getsignal(s) for s in interrupt.SIGNALS} == before
    assert interrupt.reason() is None
    interrupt.keep()  # outside handling(): the Python API keeps Ctrl-C as KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
