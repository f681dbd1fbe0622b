"""Honest range coverage: the interval a branch traced, against the requested one, with the remedy.

The synthetic branches are written by hand (a branch that folds back and leaves the range where it started,
one that crosses the whole range, one stopped by the step limit); the clearance oscillator at its default
forcing is the case of the issue (its branch from Omega = 0.5 turns at the fold near 0.5625 and leaves at 0.49).
"""

from __future__ import annotations

import json

import pytest

from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_response
from modelgen.cli import main
from modelgen.coverage import coverage, response_coverage


def test_a_branch_that_turns_back_covers_only_up_to_its_fold():
    values = [0.5, 0.52, 0.55, 0.5625, 0.55, 0.52, 0.49]      # up to a fold at 0.5625, back out below 0.5
    c = coverage(values, 0.5, 2.5, "up")
    assert c.covered == (0.5, 0.5625) and c.fraction == pytest.approx(0.0625 / 2.0)
    assert not c.complete and "left the range at its low end, where it started" in c.message
    assert "--down" in c.remedy and "--ds" in c.remedy
    down = coverage([2.5, 2.4, 2.45, 2.6], 0.5, 2.5, "down")
    assert down.covered == (2.4, 2.5) and "no --down" in down.remedy


def test_a_branch_across_the_range_is_complete_and_says_nothing():
    c = coverage([0.5, 0.9, 1.2, 1.1, 1.6, 2.51], 0.5, 2.5, "up")
    assert c.complete and c.covered == (0.5, 2.5) and c.message == ""


def test_a_branch_stopped_by_the_step_limit_says_so():
    c = coverage([0.5, 0.7, 0.9], 0.5, 2.5, "up", status="max-steps")
    assert c.covered == (0.5, 0.9) and "step limit" in c.message and "--max-steps" in c.remedy


def test_clearance_oscillator_coverage_in_text_and_json(capsys):
    argv = ["hb", "clearance-oscillator", "--omega-min", "0.5", "--omega-max", "2.5", "--harmonics", "4"]
    assert main(argv + ["--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    omegas = [pt["omega"] for pt in data["branch"]]
    covered = data["covered"]
    assert covered["covered"] == [0.5, pytest.approx(max(omegas))] and max(omegas) < 0.6
    assert covered["complete"] is False and covered["fraction"] < 0.05
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "covered only 0.5-0.56" in text and "start from the high end (--down)" in text
    assert "points; partial coverage: left the range" in text.splitlines()[0]
    assert main(argv + ["--down", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["covered"]["complete"] is True


@pytest.mark.heavy
def test_a_band_that_straddles_the_start_of_the_range_is_found_whole(seed_case_1):
    """The seed at kappa = 0.25 has the band 1224.98-1371.75 Hz: traced up from 1300 Hz or down from 1300 Hz
    (the start inside it), HB and shooting put both folds where a trace from 1000 Hz (outside it) does."""
    model = seed_case_1.with_values({"kappa": 0.25})
    hz = model.omega_from_hz
    outside = frequency_response(model, hz(1000), hz(1500))
    reference = sorted(e.f_hz for e in outside.folds)
    assert len(reference) == 2 and reference[0] < 1300 < reference[1]
    up = frequency_response(model, hz(1300), hz(1500))
    assert sorted(e.f_hz for e in up.folds) == pytest.approx(reference, rel=1e-9)
    assert len(up.multivalued_bands()) == 1
    assert up.multivalued_bands()[0] == pytest.approx(outside.multivalued_bands()[0], rel=1e-9)
    assert response_coverage(up, hz(1300), hz(1500)).complete
    down = shooting_response(model, hz(1100), hz(1300), direction="down", switch=False)[0]
    assert sorted(e.f_hz for e in down.folds) == pytest.approx(reference, rel=1e-5)
    assert response_coverage(down, hz(1100), hz(1300), "down").complete


@pytest.mark.heavy
def test_a_range_inside_a_band_is_traced_through_both_folds_beyond_it(seed_case_1):
    """1420-1430 Hz lies inside the seed's band 1383.83-1436.03 Hz, both folds outside it: traced up from 1420 Hz
    the branch leaves at 1430 Hz, turns at the upper fold, crosses the range back, turns at the lower fold and
    crosses it a third time, so HB and shooting find both folds where a trace over 1000-1500 Hz does, and the
    whole range is multi-valued."""
    hz = seed_case_1.omega_from_hz
    reference = sorted(e.f_hz for e in frequency_response(seed_case_1, hz(1000), hz(1500)).folds)
    assert len(reference) == 2 and reference[0] < 1420 and reference[1] > 1430
    inside = frequency_response(seed_case_1, hz(1420), hz(1430))
    assert sorted(e.f_hz for e in inside.folds) == pytest.approx(reference, rel=1e-9)
    (band,) = inside.multivalued_bands()
    assert band[0] <= 1420 and band[1] >= 1430
    shot = shooting_response(seed_case_1, hz(1420), hz(1430), switch=False)[0]
    assert sorted(e.f_hz for e in shot.folds) == pytest.approx(reference, rel=1e-5)
    assert response_coverage(shot, hz(1420), hz(1430)).complete
