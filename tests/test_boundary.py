"""Fold and period-doubling curves: self-consistency with one-parameter continuations, HB against shooting,
cusps, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from modelgen.analyses.boundary import boundary
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_response
from modelgen.cli import main
from modelgen.process.errors import ModelgenError


@pytest.fixture(scope="module")
def kappa_boundary(seed_case_1):
    """Seed model, case I, kappa 0.12-0.3 from 0.2, by shooting (fold curve through its cusp, the PD tongue)."""
    model = seed_case_1
    return model, boundary(model, "kappa", 0.12, 0.3, model.omega_from_hz(1000), model.omega_from_hz(3400),
                           method="shoot")


@pytest.mark.heavy
def test_curves_found_and_joined_through_their_turning_points(kappa_boundary):
    _, result = kappa_boundary
    kinds = sorted((c.kind, c.period) for c in result.curves)
    # both folds on one curve (a cusp), both PDs on one (a tongue), and the fold of the period-2 branch
    assert kinds == [("fold", 1), ("fold", 2), ("period-doubling", 1)]
    assert len(result.cusps) == 1 and len(result.tongue_tips) == 1
    assert all(c.status == "completed" for c in result.curves)


@pytest.mark.heavy
def test_the_fold_of_the_period_doubled_branch_is_traced(kappa_boundary):
    """At kappa = 0.25 the period-2 branch born at the subcritical period doubling turns at a fold far below
    it; the traced curve passes through that fold of an independent one-parameter shooting with switching."""
    model, result = kappa_boundary
    at = model.with_values({"kappa": 0.25})
    branches = shooting_response(at, at.omega_from_hz(2000), at.omega_from_hz(3400), max_switches=2)
    (doubled,) = [b for b in branches if b.nu == 2]
    folds = sorted(e.f_hz for e in doubled.folds)
    traced = result.period_two_folds_at(0.25)
    assert folds and all(min(abs(t - f) / f for t in traced) < 1e-4 for f in folds), (folds, traced)


@pytest.mark.heavy
@pytest.mark.parametrize("method", ["shoot", "hb"])
def test_every_traced_point_is_a_bifurcation_of_the_one_parameter_continuation(kappa_boundary, method):
    """At several kappa of the curves, a frequency response at that kappa has its folds and period doublings
    at the curve's frequencies (1e-4 relative: the issue's criterion)."""
    model, result = kappa_boundary
    fold = next(c for c in result.curves if c.kind == "fold")
    for value in (0.16, 0.26):
        expected = sorted(fold.frequencies_at(value))
        assert len(expected) == 2
        at = model.with_values({"kappa": value})
        lo, hi = at.omega_from_hz(expected[0] - 15), at.omega_from_hz(expected[1] + 15)
        if method == "hb":
            response = frequency_response(at, lo, hi)
        else:
            response = shooting_response(at, lo, hi, switch=False)[0]
        found = sorted(e.f_hz for e in response.folds)
        assert np.allclose(found, expected, rtol=1e-4), (value, found, expected)
    pd = next(c for c in result.curves if c.kind == "period-doubling")
    value = 0.25
    expected = sorted(pd.frequencies_at(value))
    at = model.with_values({"kappa": value})
    response = shooting_response(at, at.omega_from_hz(expected[0] - 20), at.omega_from_hz(expected[1] + 20),
                                 switch=False)[0]
    found = sorted(e.f_hz for e in response.events if e.kind == "period-doubling")
    assert np.allclose(found, expected, rtol=1e-4), (found, expected)


@pytest.mark.heavy
def test_folds_of_a_continuation_in_the_parameter_lie_on_the_fold_curve(kappa_boundary, capsys):
    """``hb --param kappa`` at a fixed 1420 Hz turns at two values of kappa (HB, H = 10); the fold curve traced
    by shooting in (frequency, kappa), another route to the same points, passes 1420 Hz at both (HB and shooting
    fold curves agree to 2e-5)."""
    _, result = kappa_boundary
    code = main(["hb", "double-mesh-helical", "--param", "kappa", "--pmin", "0.13", "--pmax", "0.3", "--fm", "1420",
                 "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["parameter"] == "kappa" and data["status"] == "completed"
    assert all(pt["f_hz"] == pytest.approx(1420, rel=1e-12) for pt in data["branch"])
    values = sorted(f["parameter_value"] for f in data["folds"])
    assert len(values) == 2 and 0.13 < values[0] < values[1] < 0.3
    fold = next(c for c in result.curves if c.kind == "fold" and c.period == 1)
    for value in values:
        assert min(abs(f - 1420) for f in fold.frequencies_at(value)) < 2e-5 * 1420, (value, fold.frequencies_at(value))


@pytest.mark.heavy
def test_harmonic_balance_and_shooting_curves_agree(kappa_boundary):
    model, shot = kappa_boundary
    hb = boundary(model, "kappa", 0.12, 0.3, model.omega_from_hz(1300), model.omega_from_hz(1500), method="hb")
    fold_hb = next(c for c in hb.curves if c.kind == "fold")
    fold_sh = next(c for c in shot.curves if c.kind == "fold")
    for value in (0.15, 0.2, 0.25, 0.3):
        assert np.allclose(sorted(fold_hb.frequencies_at(value)), sorted(fold_sh.frequencies_at(value)), rtol=2e-5)
    assert hb.cusps[0].value == pytest.approx(shot.cusps[0].value, rel=1e-4)
    assert hb.cusps[0].f_hz == pytest.approx(shot.cusps[0].f_hz, rel=2e-5)


@pytest.mark.heavy
def test_cusp_converges_as_the_discretisation_is_refined(seed_case_1):
    """The cusp in kappa from shooting at 50, 100 and 200 steps per period: differences shrink as N^-4."""
    model = seed_case_1
    cusps = []
    for steps in (50, 100, 200):
        result = boundary(model, "kappa", 0.12, 0.22, model.omega_from_hz(1300), model.omega_from_hz(1500),
                          method="shoot", steps=steps)
        (cusp,) = result.cusps
        cusps.append(cusp.value)
    first, second = abs(cusps[0] - cusps[2]), abs(cusps[1] - cusps[2])
    assert second < first / 4 and second < 1e-6, cusps


def test_bad_input_is_refused(seed_case_1):
    model = seed_case_1
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    with pytest.raises(ModelgenError, match="not a numeric parameter"):
        boundary(model, "kapa", 0.1, 0.3, lo, hi)
    with pytest.raises(ModelgenError, match="kappa"):
        boundary(model, "kappa", 0.1, 1.2, lo, hi)  # kappa must stay below 1
    with pytest.raises(ModelgenError, match="outside"):
        boundary(model, "kappa", 0.3, 0.5, lo, hi)  # the starting value 0.2 is not in the range
    with pytest.raises(ModelgenError, match="zeta"):
        boundary(model, "zeta", -0.1, 0.1, lo, hi)  # negative damping
    with pytest.raises(ModelgenError, match="time scale"):
        boundary(model, "k_mesh", 4e8, 6e8, lo, hi)  # the curves' frequencies would follow omega_h


@pytest.mark.heavy
def test_cli_boundary_json(tmp_path, capsys):
    plot = tmp_path / "boundary.png"
    code = main(["boundary", "double-mesh-helical", "--param", "kappa", "--pmin", "0.14", "--pmax", "0.22",
                 "--fmin", "1300", "--fmax", "1500", "--method", "shoot", "--json", "--plot", str(plot)])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    (curve,) = data["curves"]
    assert curve["type"] == "fold" and {"f_hz", "kappa"} <= set(curve["points"][0])
    (cusp,) = data["cusps"]
    assert 0.14 < cusp["kappa"] < 0.15 and 1490 < cusp["f_hz"] < 1510
    at_start = next(b for b in data["bands"] if abs(b["value"] - 0.2) < 1e-12)
    (band,) = at_start["multivalued_hz"]
    folds = sorted(f["f_hz"] for f in data["start_response"]["folds"])
    assert np.allclose(band, folds, rtol=1e-6)
    below = [b for b in data["bands"] if b["value"] < cusp["kappa"]]
    assert below and all(not b["multivalued_hz"] for b in below)  # no jumps below the cusp
    assert plot.stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    (["--param", "nope", "--pmin", "0.1", "--pmax", "0.3"], "not a numeric parameter"),
    (["--param", "kappa", "--pmin", "0.1", "--pmax", "1.5"], "kappa"),
])
def test_cli_boundary_bad_input_is_one_line(args, message, capsys):
    code = main(["boundary", "double-mesh-helical", *args, "--fmin", "1300", "--fmax", "1500"])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


BOUNDARY = ["boundary", "spur-pair", "--param", "kappa", "--pmin", "0.15", "--pmax", "0.25", "--fmin", "1300",
            "--fmax", "2000", "--harmonics", "6", "--json"]


def _result_file(path) -> dict:
    data = json.loads(path.read_text())
    for key in ("provenance", "out"):
        data.pop(key, None)
    return data


@pytest.fixture(scope="module")
def whole_boundary(tmp_path_factory):
    """The spur pair's boundary in kappa, uninterrupted, as --out writes it, and its count of continuation
    points (progress calls)."""
    from modelgen.runner import Run

    path = tmp_path_factory.mktemp("boundary") / "whole.json"
    calls = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Run, "progress", lambda run, n, lam: calls.append(n))
        assert main([*BOUNDARY, "--out", str(path)]) == 0
    return path, len(calls)


@pytest.mark.heavy
@pytest.mark.parametrize("at", [50, 130, 200, 270, 350])
def test_a_boundary_interrupted_by_sigint_resumes_to_the_uninterrupted_result(tmp_path, monkeypatch, capsys, at,
                                                                             whole_boundary):
    """SIGINT at the at-th continuation point of the spur pair's boundary (of its 422: the response at
    kappa = 0.2, points 1-111; the two fold curves, 112-165, the second half of the first from 124; the
    responses at 0.15, 166-252, and at 0.25, 253-422, whose band straddles 1300 Hz: its trace from 1300 Hz
    turns back out of the range at 292 and it is traced again from 650 Hz): exit 130, a partial file;
    --resume gives the uninterrupted file, curves, responses and the solver record, to the bit."""
    import os
    import signal

    from modelgen.runner import Run

    (whole, points), part = whole_boundary, tmp_path / "part.json"
    calls, sent = [], []

    def progress(run, n, lam):
        calls.append(n)
        if len(calls) == at and not sent:
            sent.append(os.kill(os.getpid(), signal.SIGINT))

    monkeypatch.setattr(Run, "progress", progress)
    assert main([*BOUNDARY, "--out", str(part)]) == 130
    err = capsys.readouterr().err
    assert f"--resume {part}" in err and len(err.strip().splitlines()) == 1, err
    kept = json.loads(part.read_text())
    assert kept["partial"].startswith("interrupted by SIGINT: ")
    calls.clear()
    assert main([*BOUNDARY, "--resume", str(part)]) == 0
    assert len(calls) < points  # the finished responses are not computed again (an interrupted curve is)
    assert _result_file(part) == _result_file(whole)


@pytest.mark.heavy
def test_a_boundary_file_of_another_range_or_command_is_refused(tmp_path, capsys, whole_boundary):
    out, _ = whole_boundary
    other = [*BOUNDARY[:7], "0.3", *BOUNDARY[8:]]
    assert main([*other, "--resume", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"modelgen: error: cannot resume from {out}: it was made with other settings: "
                   "settings.pmax: 0.25 -> 0.3")
    hb = tmp_path / "hb.json"
    assert main(["hb", "spur-pair", "--fmin", "1300", "--fmax", "1400", "--harmonics", "6", "--json",
                 "--out", str(hb)]) == 0
    capsys.readouterr()
    assert main([*BOUNDARY, "--resume", str(hb)]) == 2
    assert "it holds the result of 'modelgen hb', not of 'modelgen boundary'" in capsys.readouterr().err
