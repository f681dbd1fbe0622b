"""Sizes before allocation: the estimates, and refusals that say what would fit.

References: the sizes of the arrays the harmonic balance and shooting build
(a dense Jacobian of n unknowns is 8 n^2 bytes), the peak resident size of a
real harmonic-balance run (traced allocations), and the largest size that fits found by the refusal
itself checked from both sides.
"""

from __future__ import annotations

import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from modelgen.process import memory
from modelgen.process.errors import SolveError
from modelgen.solvers import hb, shooting

REPO = Path(__file__).resolve().parents[1]


def test_available_memory_is_positive_and_follows_an_address_space_limit():
    available = memory.available_bytes()
    assert 10**8 < available < 10**15
    script = ("import resource; resource.setrlimit(resource.RLIMIT_AS, (2 * 10**9, resource.RLIM_INFINITY));"
              "from modelgen.process.memory import available_bytes; print(available_bytes())")
    limited = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO,
                             env={"PYTHONPATH": str(REPO)}, timeout=60)
    assert limited.returncode == 0, limited.stderr
    if available > 3 * 10**9:
        assert int(limited.stdout) == 2 * 10**9


def test_estimates_hold_the_dense_jacobians():
    n = 5 * 81  # the seed model at H = 40
    assert hb.memory_estimate(5, 40, 162, 4) >= 8 * 8 * n * n
    m = 4 * 10  # four segments of the seed model
    assert shooting.memory_estimate(10, 24, 200, 4, 1) >= 8 * 8 * m * m + 8 * 200 * 34


@pytest.mark.heavy
def test_the_hb_estimate_bounds_a_measured_peak():
    """duffing at H = 400: the peak of the arrays allocated during a continuation stays below the estimate."""
    from modelgen.analyses.hb import frequency_response
    from modelgen.pipeline import load_model

    model = load_model("duffing", {"gamma": 0.1})
    model.kernel()
    tracemalloc.start()  # NumPy reports its array buffers to tracemalloc
    try:
        frequency_response(model, 0.8, 0.9, harmonics=400, max_steps=2)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    estimate = hb.memory_estimate(1, 400, hb.default_samples(400), 0, varying=hb.varying_entries(model.casadi))
    assert 0.5 * estimate < peak < estimate, (peak, estimate)


def test_varying_entries_are_the_ones_that_depend_on_time_or_state(seed_case_1, duffing):
    # duffing: only d(x'')/dx (the cubic term); the seed model: the two meshes' k(t) f(u) and contact terms,
    # not the shafts' and axial springs' constants nor the viscous damping
    assert hb.varying_entries(duffing.casadi) == 1
    assert 0 < hb.varying_entries(seed_case_1.casadi) < 2 * 5**2


def test_hb_refusal_names_the_largest_h_that_fits(monkeypatch):
    monkeypatch.setattr(memory, "available_bytes", lambda: 2 * 10**9)
    with pytest.raises(SolveError) as info:
        hb.check_memory(5, 1000, hb.default_samples(1000), 4)
    message = str(info.value)
    assert "needs about" in message and "2 GB available" in message and "\n" not in message
    largest = int(message.rsplit("at most H = ", 1)[1].split()[0])
    hb.check_memory(5, largest, hb.default_samples(largest), 4)  # fits
    with pytest.raises(SolveError):
        hb.check_memory(5, largest + 1, hb.default_samples(largest + 1), 4)


def test_hb_refusal_of_too_many_nodes_names_the_largest_n(monkeypatch):
    monkeypatch.setattr(memory, "available_bytes", lambda: 10**9)
    with pytest.raises(SolveError, match=r"at most N = (\d+) nodes fit with H = 10") as info:
        hb.check_memory(5, 10, 10**8, 4)
    largest = int(str(info.value).rsplit("at most N = ", 1)[1].split()[0])
    hb.check_memory(5, 10, largest, 4)
    with pytest.raises(SolveError):
        hb.check_memory(5, 10, largest + 1, 4)


def test_shooting_refusal_with_switching_says_what_no_switch_needs(duffing, monkeypatch):
    from modelgen.analyses.shooting import shooting_response

    single = shooting.memory_estimate(2, 3, 200_000, 1, 1)
    monkeypatch.setattr(memory, "available_bytes", lambda: 2 * single)  # the branch fits, period 16 T does not
    with pytest.raises(SolveError, match="--no-switch needs about"):
        shooting_response(duffing, 0.8, 1.2, steps=200_000)


def test_a_map_is_refused_when_its_workers_together_cannot_fit(duffing, monkeypatch):
    from modelgen.analyses.maps import MapSettings, check_memory

    settings = MapSettings(0.1, 0.3, method="hb", harmonics=400)
    each = hb.memory_estimate(1, 400, hb.default_samples(400), 0, varying=1)
    monkeypatch.setattr(memory, "available_bytes", lambda: int(1.5 * each))
    check_memory(duffing, settings, 1)  # one task fits
    with pytest.raises(SolveError, match="2 hb tasks at once .* use fewer --workers"):
        check_memory(duffing, settings, 2)
    with pytest.raises(SolveError, match="at most H ="):
        check_memory(duffing, MapSettings(0.1, 0.3, method="hb", harmonics=4000), 1)
