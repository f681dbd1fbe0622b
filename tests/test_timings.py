"""Seconds per part of a command: nesting on a controlled clock, and the ``timings`` of a JSON result."""

from __future__ import annotations

import json

import pytest

from modelgen.process import timings
from modelgen.cli import main


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_an_inner_part_pauses_the_outer_one_and_solve_is_the_rest(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(timings.time, "perf_counter", clock)
    watch = timings.Stopwatch()
    clock.now += 1.0                        # argument parsing and the analysis: solve
    with watch.part("load"):
        clock.now += 2.0
        with watch.part("setup"):           # a kernel compiled while the model loads
            clock.now += 4.0
        clock.now += 0.5
    clock.now += 8.0                        # solve
    with watch.part("output"):
        clock.now += 0.25
    seconds = watch.snapshot()
    assert seconds == {"load": 2.5, "setup": 4.0, "solve": 9.0, "output": 0.25, "total": 15.75}


def test_json_results_carry_timings_and_verbose_prints_them(capsys):
    assert main(["hb", "duffing", "--omega-min", "0.8", "--omega-max", "1.6", "--harmonics", "3", "--json",
                 "--verbose"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    seconds = data["timings"]
    assert set(seconds) >= {"load", "setup", "solve", "output", "total"}
    assert all(value >= 0 for value in seconds.values())
    assert seconds["total"] == pytest.approx(sum(v for k, v in seconds.items() if k != "total"), abs=1e-5)
    line = [l for l in captured.err.splitlines() if "timings:" in l]
    assert len(line) == 1 and "solve" in line[0]
