"""Going on from a partial result file (``--resume FILE``).

A file can be resumed by the command that wrote it: the same verb, model,
equations, parameter values and solver settings (its provenance says which).
It holds what the run needs to go on exactly where it stopped: a sweep the
finished frequencies of each direction with the state at the end of each, a
continuation the solver record of every branch traced (points, tangents,
multipliers, events, the next step size).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..process.errors import ModelgenError
from ..measures import coordinate_indices
from ..pipeline import Model
from .provenance import differences
from .results import StoredResult
from ..solvers.continuation import Branch
from ..solvers.integrate import SweepBranch, SweepPoint
from ..solvers.records import branch_from_record


def check_resumable(stored: StoredResult, now: dict[str, Any]) -> None:
    """Refuse a file that another command, model, parameter set or settings made (one line: what differs).

    ``now`` holds this command's ``models`` and ``settings`` as its provenance records them.
    """
    name = stored.path
    before = stored.provenance
    if not isinstance(before, dict) or "settings" not in before:
        raise ModelgenError(f"cannot resume from {name}: it has no provenance (not written by this modelgen)")
    verb = before["settings"].get("command")
    if verb != now["settings"].get("command"):
        raise ModelgenError(f"cannot resume from {name}: it holds the result of 'modelgen {verb}', "
                            f"not of 'modelgen {now['settings'].get('command')}'")
    changed = differences({"models": before.get("models"), "settings": before["settings"]},
                          {"models": now["models"], "settings": now["settings"]})
    if changed:
        more = f" (and {len(changed) - 3} more)" if len(changed) > 3 else ""
        raise ModelgenError(f"cannot resume from {name}: it was made with other settings: "
                            f"{'; '.join(changed[:3])}{more}")


def sweep_branches(stored: StoredResult, model: Model, f_hz: Sequence[float],
                   directions: Sequence[str]) -> dict[str, SweepBranch]:
    """The branches of a sweep file as the sweep returned them, checked against this command's grid."""
    branches = stored.data.get("branches")
    if not isinstance(branches, dict):
        raise ModelgenError(f"cannot resume from {stored.path}: it holds no sweep")
    keys = ["f_hz", "omega", *(f"{name}_{kind}" for name in coordinate_indices(model.casadi)
                                for kind in ("max", "min", "mean", "rms", "amplitude"))]
    unknown = np.full(len(model.casadi.outputs), np.nan)
    grid = np.asarray(f_hz, dtype=float)
    result = {}
    for direction, columns in branches.items():
        if direction not in directions:
            raise ModelgenError(f"cannot resume from {stored.path}: it holds a '{direction}' sweep, "
                                f"this command sweeps {' and '.join(directions)}")
        order = grid if direction == "up" else grid[::-1]
        try:
            f = np.asarray(columns.get("f_hz", []), dtype=float)
            states = np.asarray(columns.get("state", []), dtype=float).reshape(len(f), model.casadi.n_states)
            rows = [{key: float(columns[key][k]) for key in keys} for k in range(len(f))]
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ModelgenError(f"cannot resume from {stored.path}: its {direction} sweep is incomplete "
                                f"({type(exc).__name__}: {exc})") from None
        if len(f) > len(order) or not np.allclose(f, order[:len(f)], rtol=1e-9, atol=0):
            raise ModelgenError(f"cannot resume from {stored.path}: its {direction} frequencies are not the "
                                "first ones of this command's grid")
        points = tuple(SweepPoint(model.omega_from_hz(order[k]), unknown, unknown, unknown, unknown,
                                  states[k][None, :], rows[k]) for k in range(len(f)))
        result[direction] = SweepBranch(direction, points, columns.get("error"), columns.get("interrupted"))
    return result


def continuation_branches(stored: StoredResult) -> list[tuple[int, Branch]]:
    """(nu, solver branch) of every branch a continuation file holds, in the order they were traced."""
    records = stored.data.get("continuation")
    if not isinstance(records, list) or not records:
        raise ModelgenError(f"cannot resume from {stored.path}: it holds no continuation record "
                            "(resume from the file written by --out)")
    try:
        return [(int(r["nu"]), branch_from_record(r["branch"])) for r in records]
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelgenError(f"cannot resume from {stored.path}: {exc}") from None
    except ModelgenError as exc:
        raise ModelgenError(f"cannot resume from {stored.path}: {exc}") from None
