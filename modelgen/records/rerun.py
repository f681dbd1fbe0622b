"""``modelgen rerun FILE``: run the command that made a result again and say whether it reproduces.

The command comes from the file's provenance. It is run as a new process, in
the directory it was first run in (if that still exists), with its output
sent to a temporary file of the same kind (or captured from ``--json``) and
without ``--plot`` or ``--resume`` (a resumed result is reproduced by the
whole run). Then every value of the old result is compared with the new one.
A partial result is compared with the beginning of the complete rerun: its
lists as prefixes, summaries of the whole (jumps, bands, how a branch ended)
left out. The provenance records are compared too, so a difference in the
results can be traced to one in the versions, the compiler or the settings.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..process.errors import ModelgenError
from .provenance import differences
from .results import read_result

DROPPED = ("--plot", "--resume", "--overlay-sweep", "--csv")  # options that take a value
NOT_RESULTS = {"provenance", "partial", "out", "csv", "plot", "continuation", "seconds", "timings"}  # timings
SUMMARIES = {"jumps", "multivalued_bands", "multivalued_bands_hz", "status", "message", "points", "interrupted"}


@dataclass
class Comparison:
    """A value-by-value comparison of a stored result with its rerun, within ``rtol`` and ``atol``; counts the values
    and names those that differ.
    """

    rtol: float
    atol: float
    prefix: bool  # the old result is partial: lists are compared as prefixes, summaries left out
    compared: int = 0
    largest: float = 0.0
    differing: list[str] = field(default_factory=list)

    def values(self, old: Any, new: Any, path: str) -> None:
        """Compare ``old`` with ``new`` recursively (dicts by key, lists by item, numbers within the tolerances),
        counting values and recording where they differ under ``path``.
        """
        if isinstance(old, dict):
            if not isinstance(new, dict):
                self.differing.append(f"{path}: {type(old).__name__} -> {type(new).__name__}")
                return
            for key, value in old.items():
                if key in NOT_RESULTS or (self.prefix and key in SUMMARIES):
                    continue
                if key not in new:
                    self.differing.append(f"{path}{key}: missing in the rerun")
                    continue
                self.values(value, new[key], f"{path}{key}.")
        elif isinstance(old, list):
            if not isinstance(new, list):
                self.differing.append(f"{path.rstrip('.')}: list -> {type(new).__name__}")
                return
            if len(old) > len(new) or (not self.prefix and len(old) != len(new)):
                self.differing.append(f"{path.rstrip('.')}: {len(old)} entries -> {len(new)}")
                return
            for i, (a, b) in enumerate(zip(old, new)):
                self.values(a, b, f"{path.rstrip('.')}[{i}].")
        else:
            self._leaf(old, new, path.rstrip("."))

    def _leaf(self, old: Any, new: Any, path: str) -> None:
        self.compared += 1
        a, b = _number(old), _number(new)
        if a is not None and b is not None:
            if (math.isnan(a) and math.isnan(b)) or a == b:
                return
            difference = abs(a - b)
            scale = max(abs(a), abs(b))
            if scale > 0 and math.isfinite(difference):
                self.largest = max(self.largest, difference / scale)
            if not difference <= self.rtol * scale + self.atol:
                self.differing.append(f"{path}: {old!r} -> {new!r}")
        elif old != new:
            self.differing.append(f"{path}: {old!r} -> {new!r}")


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


@dataclass(frozen=True)
class RerunReport:
    """What :func:`rerun` returns: whether the result reproduces, and the lines that say so."""

    reproduces: bool
    lines: tuple[str, ...]


def _command(argv: list[str], suffix: str, directory: Path) -> tuple[list[str], Path | None]:
    """The recorded arguments with plots and resumption dropped and the result sent to a file in ``directory``
    (or to stdout with --json, for a JSON file that was printed rather than written by --out or --resume)."""
    option = "--csv" if argv[:1] == ["map"] and suffix == ".csv" else "--out"  # a map's CSV has its own option
    result, written = [], suffix != ".json"
    tokens = iter(argv)
    for token in tokens:
        name, has_value, _ = token.partition("=")
        if name in DROPPED or name == "--out":
            written = written or name in ("--out", "--resume")
            if not has_value:
                next(tokens, None)
            continue
        result.append(token)
    if written:
        out = directory / f"rerun{suffix}"
        return [*result, option, str(out)], out
    return (result if "--json" in result else [*result, "--json"]), None


def rerun(path: str | Path, rtol: float = 1e-9, atol: float = 1e-12) -> RerunReport:
    """Re-run the command that made ``path`` and compare the results (see the module docstring)."""
    stored = read_result(path)
    provenance = stored.provenance
    if not isinstance(provenance, dict) or not provenance.get("command"):
        raise ModelgenError(f"{path}: has no provenance with a command line (not written by this modelgen)")
    argv = list(provenance["command"][1:])
    cwd = provenance.get("cwd") if os.path.isdir(provenance.get("cwd") or "") else os.getcwd()
    with tempfile.TemporaryDirectory(prefix="modelgen-rerun-") as tmp:
        command, out = _command(argv, Path(path).suffix, Path(tmp))
        run = subprocess.run([sys.executable, "-m", "modelgen", *command], cwd=cwd, capture_output=True, text=True)
        if run.returncode != 0 and not (out is not None and out.exists()):
            last = (run.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise ModelgenError(f"the rerun of {path} failed (exit status {run.returncode}): {last}")
        if out is not None:
            new = read_result(out)
            new_data, new_provenance = new.data, new.provenance
        else:
            try:
                new_data = json.loads(run.stdout)
            except ValueError:
                raise ModelgenError(f"the rerun of {path} printed no JSON result") from None
            new_provenance = new_data.get("provenance")
    comparison = Comparison(rtol, atol, prefix=stored.partial is not None)
    comparison.values(stored.data, new_data, "")
    changed = differences(provenance, new_provenance or {})
    lines = [f"rerun of {path}: modelgen {' '.join(argv)}" + (f" (in {cwd})" if cwd != os.getcwd() else "")]
    lines.append("provenance: " + ("unchanged (versions, model, equations, parameters, settings, compiler)"
                                   if not changed else "changed: " + "; ".join(changed)))
    if stored.partial:
        lines.append(f"the file is partial ({stored.partial}): its values are compared with the first ones "
                     "of the complete rerun")
    if comparison.differing:
        shown = "; ".join(comparison.differing[:5])
        more = f" (and {len(comparison.differing) - 5} more)" if len(comparison.differing) > 5 else ""
        lines.append(f"does NOT reproduce: {len(comparison.differing)} of {comparison.compared} values differ "
                     f"beyond rtol {rtol:g}, atol {atol:g}: {shown}{more}")
    else:
        lines.append(f"reproduces: {comparison.compared} values agree within rtol {rtol:g}, atol {atol:g} "
                     f"(largest relative difference {comparison.largest:.3g})")
    return RerunReport(not comparison.differing and comparison.compared > 0, tuple(lines))
