"""Ctrl-C during one long ``simulate``: the run stops within a second of the key press
(issue 17), raises ``KeyboardInterrupt`` and leaves nothing half done."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

import slidercrank as sc


def _press_ctrl_c_after(seconds: float, pressed: list[float]) -> threading.Timer:
    """SIGINT to this process after ``seconds`` (what Ctrl-C in a terminal sends); the time
    of the press goes to ``pressed``."""

    def press() -> None:
        pressed.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    t = threading.Timer(seconds, press)
    t.start()
    return t


def test_ctrl_c_stops_a_long_simulate_within_a_second() -> None:
    # 2000 s of the tuned hybrid: about 20 s of computing on a quiet machine, minutes under
    # load, so a run that ignored the key would blow the bound by far.
    pressed: list[float] = []
    timer = _press_ctrl_c_after(0.5, pressed)
    try:
        with pytest.raises(KeyboardInterrupt):
            sc.simulate("hybrid", t_final=2000.0)
        stopped = time.perf_counter()
    finally:
        timer.cancel()
    assert pressed, "the key was never pressed: the run ended before 0.5 s"
    latency = stopped - pressed[0]
    assert latency < 1.0, f"simulate stopped {latency:.2f} s after Ctrl-C"
    # The next run is unaffected.
    res = sc.simulate("smc", t_final=0.2)
    assert len(res.t) > 0
