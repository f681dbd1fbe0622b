"""Response measures on synthetic signals whose answers are known by construction."""

from __future__ import annotations

import numpy as np

from modelgen.measures import contact_regime, detect_jumps, hysteresis_bands, multivalued_bands, periodicity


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


def test_hysteresis_bands_are_where_two_sweeps_differ():
    f = np.arange(100.0, 201.0)
    up = 1.0 + np.exp(-((f - 150) / 20) ** 2)
    down = up.copy()
    down[(f >= 120) & (f <= 135)] += 0.5   # one loop
    down[f >= 190] *= 1.2                  # a second one reaching the end of the grid
    down[60] += 1e-3                       # noise below the relative threshold
    assert hysteresis_bands(f, up, down) == ((120.0, 135.0), (190.0, 200.0))
    assert hysteresis_bands(f, up, up) == ()
    # a difference that is large relative to a tiny local amplitude but below the floor is not a band
    tiny_up, tiny_down = np.full(f.size, 1e-6), np.full(f.size, 2e-6)
    tiny_up[0] = tiny_down[0] = 1.0
    assert hysteresis_bands(f, tiny_up, tiny_down) == ()


def test_multivalued_bands_count_crossings_between_folds():
    # an S-shaped branch: f rises to 3, turns back to 2, rises again to 5 -> three solutions on (2, 3)
    f = np.concatenate([np.linspace(1, 3, 50), np.linspace(3, 2, 30), np.linspace(2, 5, 60)])
    assert multivalued_bands(f, [3.0, 2.0]) == ((2.0, 3.0),)
    # two overlapping loops (folds at 2, 3 and 2.5, 4) merge into one band
    f = np.concatenate([np.linspace(1, 3, 40), np.linspace(3, 2, 20), np.linspace(2, 4, 40),
                        np.linspace(4, 2.5, 30), np.linspace(2.5, 6, 40)])
    assert multivalued_bands(f, [3.0, 2.0, 4.0, 2.5]) == ((2.0, 4.0),)
    assert multivalued_bands(np.linspace(1, 5, 20), []) == ()
