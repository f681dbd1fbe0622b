"""Response measures on synthetic signals whose answers are known by construction."""

from __future__ import annotations

import numpy as np

from modelgen.analysis import contact_regime, detect_jumps, periodicity


def test_contact_regimes():
    t = np.linspace(0, 2 * np.pi, 400)
    w = 1.0
    assert contact_regime(1.5 + 0.4 * np.sin(t), w) == "no separation"
    assert contact_regime(1.2 + 0.5 * np.sin(t), w) == "single-sided impact"   # dips into the gap only
    assert contact_regime(0.5 + 2.0 * np.sin(t), w) == "double-sided impact"   # reaches u < -w
    assert contact_regime(-(1.5 + 0.4 * np.sin(t)), w) == "no separation"      # driven on the other flank
    assert contact_regime(-(0.5 + 2.0 * np.sin(t)), w) == "double-sided impact"


def test_periodicity_finds_the_smallest_period():
    base = np.array([[1.0, 0.1], [1.3, -0.2], [0.7, 0.4]])
    samples = np.vstack([base] * 6)  # period-3 motion sampled once per excitation period
    assert periodicity(samples)[0] == 3
    assert periodicity(np.vstack([base[:1]] * 10))[0] == 1
    rng = np.random.default_rng(0)
    assert periodicity(rng.normal(size=(20, 2)))[0] is None


def test_jumps_found_at_a_discontinuity_not_on_a_smooth_peak():
    f = np.linspace(100, 200, 101)
    smooth_peak = 1 / np.hypot(1 - (f / 150) ** 2, 0.05)  # sharp but continuous resonance
    step = np.where(f < 170, 0.0, 5.0)
    amplitude = smooth_peak + step
    jumps = detect_jumps("up", f, amplitude, "u1")
    assert len(jumps) == 1
    assert jumps[0].f_from_hz == f[np.flatnonzero(f < 170)[-1]] and jumps[0].f_to_hz == f[f >= 170][0]
    assert detect_jumps("up", f, smooth_peak, "u1") == []
