"""Continuation records: a branch read back from JSON is the branch written, and resuming it from any step
gives the branch of the uninterrupted run, point for point and bit for bit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from modelgen.process.errors import ModelgenError
from modelgen.solvers.continuation import Settings, continue_branch
from modelgen.solvers.records import branch_from_record, branch_record


class Ellipse:
    """x^2 + (lam / 3)^2 = 1 (folds at lam = +-3), with complex 'multipliers' that cross the unit circle."""

    def residual(self, x, lam):
        return np.array([x[0] ** 2 + (lam / 3) ** 2 - 1])

    def jacobian(self, x, lam):
        return self.residual(x, lam), np.array([[2 * x[0]]]), np.array([2 * lam / 9])

    @staticmethod
    def monitor(x, lam):
        r = 0.8 + 0.1 * lam
        return np.array([r * np.exp(0.7j), r * np.exp(-0.7j), -0.5 + 0.2 * x[0]])


SETTINGS = Settings(-4.0, 4.0, ds=0.02, ds_max=0.05, max_steps=400, lam_scale=1.37)


def _trace(stop=lambda: None, resume=None):
    return continue_branch(Ellipse(), np.array([-1.0]), 0.0, SETTINGS, 1, Ellipse.monitor, stop=stop, resume=resume)


def _stop_after(k: int):
    calls = iter(range(10**6))
    return lambda: "interrupted by a test" if next(calls) >= k else None


def _assert_same(a, b):
    assert (a.status, a.message, len(a.points), len(a.events)) == (b.status, b.message, len(b.points), len(b.events))
    for p, q in zip(a.points + tuple(e.point for e in a.events), b.points + tuple(e.point for e in b.events)):
        np.testing.assert_array_equal(p.x, q.x)
        np.testing.assert_array_equal(p.tangent, q.tangent)
        np.testing.assert_array_equal(p.multipliers, q.multipliers)
        assert (p.lam, p.iterations, p.bordered) == (q.lam, q.iterations, q.bordered)
    assert [(e.kind, e.after_index, e.located, e.bracket) for e in a.events] == \
        [(e.kind, e.after_index, e.located, e.bracket) for e in b.events]


def test_the_reference_branch_has_folds_and_neimark_sacker_points():
    branch = _trace()
    kinds = {e.kind for e in branch.events}
    assert {"fold", "neimark-sacker"} <= kinds and branch.status == "completed"


@pytest.mark.parametrize("k", [1, 7, 40, 95])
def test_interrupted_and_resumed_from_its_json_record_is_the_uninterrupted_branch(k):
    reference = _trace()
    stopped = _trace(stop=_stop_after(k))
    assert stopped.status == "interrupted" and len(stopped.points) == k + 1
    assert "interrupted by a test" in stopped.message
    assert all(e.after_index < k for e in stopped.events)
    restored = branch_from_record(json.loads(json.dumps(branch_record(stopped))))
    _assert_same(restored, stopped)
    assert restored.state.ds == stopped.state.ds
    np.testing.assert_array_equal(restored.state.u, stopped.state.u)
    np.testing.assert_array_equal(restored.state.curvature, stopped.state.curvature)
    _assert_same(_trace(resume=restored), reference)


def test_resuming_twice_and_resuming_an_ended_branch():
    reference = _trace()
    first = _trace(stop=_stop_after(20))
    second = _trace(stop=_stop_after(30), resume=first)
    assert second.status == "interrupted" and len(second.points) == 51
    _assert_same(_trace(resume=second), reference)
    assert _trace(resume=reference) is reference  # an ended branch is returned as it is


def test_a_broken_record_is_a_one_line_error():
    record = branch_record(_trace(stop=_stop_after(3)))
    del record["points"][0]["tangent"]
    with pytest.raises(ModelgenError, match="not a continuation record") as info:
        branch_from_record(record)
    assert "\n" not in str(info.value)
    with pytest.raises(ModelgenError, match="no points"):
        branch_from_record({**branch_record(_trace(stop=_stop_after(3))), "points": []})
