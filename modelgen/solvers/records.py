"""Continuation branches as JSON records, exact to the bit, so that an interrupted continuation can resume.

Python's JSON writes every float by its shortest round-trip representation
(and NaN, Infinity as tokens it reads back), so a branch read from its record
is the branch that was written: the driver goes on from it exactly as the
uninterrupted run would have.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..process.errors import ModelgenError
from .continuation import Branch, DriverState, Event, Point


def _floats(values) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def point_record(point: Point) -> dict[str, Any]:
    """A continuation point as JSON-ready data (unknowns, parameter, tangent, iterations, multipliers, bordered
    determinant).
    """
    multipliers = None if point.multipliers is None else [[float(m.real), float(m.imag)] for m in point.multipliers]
    return {"x": _floats(point.x), "lam": float(point.lam), "tangent": _floats(point.tangent),
            "iterations": int(point.iterations), "multipliers": multipliers,
            "bordered": [float(point.bordered[0]), float(point.bordered[1])]}


def point_from_record(data: dict) -> Point:
    """The continuation point stored by :func:`point_record`."""
    multipliers = data["multipliers"]
    if multipliers is not None:
        multipliers = np.array([complex(re, im) for re, im in multipliers])
    return Point(np.array(data["x"], dtype=float), float(data["lam"]), np.array(data["tangent"], dtype=float),
                 int(data["iterations"]), multipliers, (float(data["bordered"][0]), float(data["bordered"][1])))


def branch_record(branch: Branch) -> dict[str, Any]:
    """Everything the driver needs to go on: points with tangents and multipliers, events, its state."""
    state = branch.state
    return {
        "status": branch.status, "message": branch.message,
        "state": None if state is None else {
            "u": _floats(state.u), "ds": float(state.ds),
            "curvature": None if state.curvature is None else _floats(state.curvature),
            "reference": None if state.reference is None else _floats(state.reference)},
        "points": [point_record(p) for p in branch.points],
        "events": [{"kind": e.kind, "after_index": e.after_index, "located": e.located,
                    "bracket": None if e.bracket is None else [float(b) for b in e.bracket],
                    "point": point_record(e.point)} for e in branch.events],
    }


def branch_from_record(data: dict) -> Branch:
    """The branch of a record; a record that is not one ends in a one-line error."""
    try:
        points = tuple(point_from_record(p) for p in data["points"])
        events = tuple(Event(e["kind"], point_from_record(e["point"]), int(e["after_index"]), bool(e["located"]),
                             None if e["bracket"] is None else (float(e["bracket"][0]), float(e["bracket"][1])))
                       for e in data["events"])
        state = data["state"]
        if state is not None:
            curvature = None if state["curvature"] is None else np.array(state["curvature"], dtype=float)
            reference = state.get("reference")  # records of earlier versions have none
            state = DriverState(np.array(state["u"], dtype=float), float(state["ds"]), curvature,
                                None if reference is None else np.array(reference, dtype=float))
        branch = Branch(points, events, str(data["status"]), str(data["message"]), state)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ModelgenError(f"not a continuation record ({type(exc).__name__}: {exc})") from None
    if not points:
        raise ModelgenError("the continuation record has no points")
    return branch
