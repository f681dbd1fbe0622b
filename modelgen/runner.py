"""What every analysis verb does around its analysis, for the command line and for scripts.

A :class:`Run` is one analysis run: the command it is (``"hb"``, ``"shoot"``,
``"sweep"``, ...), its models, the solver settings that make its result what it
is, and where the result goes. It gives the stored result to go on from
(checked against this run), the progress callbacks, the provenance record, the
result written (with its continuation record) and the exit status, and says on
stderr what an interruption kept. The command line builds one from its
arguments; a script builds one directly::

    from modelgen import load_model
    from modelgen.analyses.hb import frequency_response
    from modelgen.records.results import response_data
    from modelgen.runner import Run, RunSettings, continuation_partial

    model = load_model("duffing")
    settings = RunSettings("hb", {"omega_min": 0.8, "omega_max": 1.4}, reference="duffing", out="duffing.json")
    with Run(settings, [model]) as run:       # Ctrl-C now keeps the points finished
        stored = run.continuation_branches()  # with resume="duffing.json": the branch to go on from
        response = frequency_response(model, 0.8, 1.4, progress=run.progress,
                                      resume=stored[0][1] if stored else None)
        data = {**response_data(response), "partial": continuation_partial([response]),
                "provenance": run.provenance(model.kernel())}
        run.write_continuation(data, [response])
        code = run.exit_code(data["partial"], data.get("out"), "points")   # None: complete
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .process import interrupt
from .process.errors import ModelgenError

if TYPE_CHECKING:
    from .pipeline import Model
    from .process.progress import ProgressBar
    from .records.results import StoredResult
    from .solvers.continuation import Branch

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def check_suffix(path: str | None, suffixes: tuple[str, ...], option: str) -> None:
    """Refuse an output path whose suffix is not one of ``suffixes`` (``option`` names it in the message)."""
    if path is not None and Path(path).suffix not in suffixes:
        raise ModelgenError(f"{option} must end in {' or '.join(suffixes)}, got '{path}'")


def emit(data: dict, text: str, as_json: bool) -> None:
    """Print the result: ``data`` as JSON with the timings so far, or ``text``."""
    from .process.timings import WATCH, part

    with part("output"):
        if as_json:
            data["timings"] = WATCH.snapshot()
        print(json.dumps(data, indent=2) if as_json else text)


def announce_build(model: Model, quiet: bool = False) -> None:
    """Say so on stderr when the model is about to be derived and compiled (seconds, once; cached afterwards)."""
    from .numeric import model_cache

    key = model.derivation_key
    if not quiet and (key is None or model_cache.load(key, "casadi") is None):
        print("[modelgen] deriving and compiling the model (cached after the first run)", file=sys.stderr)


def continuation_partial(responses: Sequence) -> str | None:
    """Why a continuation is partial: which branch a signal stopped, after how many points, where (None: complete)."""
    stopped = next((r for r in responses if r.interrupted), None)
    if stopped is None:
        return None
    which = "the branch" if stopped is responses[0] else f"the period-{stopped.nu} branch"
    where = f", up to {stopped.points[-1].f_hz:.6g} Hz" if stopped.points and stopped.parameter is None else ""
    return f"{interrupt.reason() or 'interrupted'}: {which} has {len(stopped.points)} points{where}"


def continuation_record(responses: Sequence) -> list[dict]:
    """The solver record of every branch of a continuation (what ``--resume`` goes on from)."""
    from .solvers.records import branch_record

    return [{"nu": r.nu, "branch": branch_record(r.solver_branch)} for r in responses]


@dataclass(frozen=True)
class RunSettings:
    """What one run is and where its result goes.

    ``settings`` are the solver settings that make the result what it is (recorded in its provenance after
    ``command``, compared when a run resumes); ``reference`` is the model as the user named it (a built-in name
    or a file). The result goes to ``out``, or to ``resume`` (the file gone on from) without it. ``quiet``: no
    progress on stderr (there is none either when stderr is not a terminal); ``json``: :meth:`Run.emit` prints
    JSON. ``argv``: the command line recorded (default: the process's).
    """

    command: str
    settings: Mapping[str, Any] = field(default_factory=dict)
    reference: str | None = None
    out: str | None = None
    resume: str | None = None
    quiet: bool = False
    json: bool = False
    argv: Sequence[str] | None = None


class Run:
    """One analysis run of ``models`` (see the module's docstring); a context manager that keeps finished points
    on SIGINT and SIGTERM when the command line has not done so already."""

    def __init__(self, settings: RunSettings, models: Sequence[Model], stream=None):
        self.settings = settings
        self.models = list(models)
        self.stream = stream or sys.stderr
        self._handling = None

    def __enter__(self) -> Run:
        if not interrupt.active():
            self._handling = interrupt.handling()
            self._handling.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self._handling is not None:
            self._handling.__exit__(*exc)
            self._handling = None

    @property
    def destination(self) -> str | None:
        """Where the result is written: ``out``, else the file resumed from, else nowhere (None)."""
        return self.settings.out or self.settings.resume

    @property
    def quiet(self) -> bool:
        """No progress on stderr: asked for, or JSON output, or stderr not a terminal."""
        return self.settings.quiet or self.settings.json or not self.stream.isatty()

    def record(self) -> dict[str, Any]:
        """What makes the result what it is: the models (equations, every parameter) and the solver settings."""
        from .records.provenance import model_record

        settings = {"command": self.settings.command, **self.settings.settings}
        return {"models": [model_record(m, self.settings.reference) for m in self.models], "settings": settings}

    def provenance(self, kernel=None) -> dict[str, Any]:
        """The provenance record of the result (``kernel``: the compiled kernel it ran on, if any)."""
        from .records.provenance import provenance

        record = self.record()
        argv = None if self.settings.argv is None else list(self.settings.argv)
        result = provenance([(m, self.settings.reference) for m in self.models], record["settings"], kernel, argv)
        if self.settings.resume:
            result["resumed_from"] = str(self.settings.resume)
        return result

    @cached_property
    def stored(self) -> StoredResult | None:
        """The file to resume from, read and checked against this run (None without one)."""
        if not self.settings.resume:
            return None
        from .records.resume import check_resumable
        from .records.results import read_result

        stored = read_result(self.settings.resume)
        check_resumable(stored, self.record())
        return stored

    def continuation_branches(self) -> list[tuple[int, Branch]]:
        """(nu, solver branch) of every branch of the stored continuation to go on from (none without one)."""
        from .records.resume import continuation_branches

        return continuation_branches(self.stored) if self.stored else []

    def progress(self, points: int, value: float) -> None:
        """Progress callback of a continuation: one line, rewritten in place, unless quiet."""
        if not self.quiet:
            self.stream.write(f"\r[modelgen] continuation: {points} points, at {value:.6g}   ")
            self.stream.flush()

    def bar(self, label: str, describe: Callable[[float], str] | None = None) -> ProgressBar:
        """A progress bar (sweeps, maps), shown unless quiet."""
        from .process.progress import ProgressBar

        return ProgressBar(label, enabled=not self.quiet, stream=self.stream, describe=describe)

    def end_line(self) -> None:
        """End the progress line (unless quiet)."""
        if not self.quiet:
            self.stream.write("\n")

    def announce_build(self) -> None:
        """Say so when the (first) model is about to be derived and compiled, unless quiet."""
        announce_build(self.models[0], self.quiet)

    def write_json(self, data: dict, continuation: list | dict | None = None, timings: bool = False) -> str | None:
        """Write ``data`` (with its ``continuation`` record, the timings so far if asked) to :attr:`destination`;
        sets and returns ``data["out"]`` (None: nowhere to write)."""
        from .records.results import write_json
        from .process.timings import WATCH, part

        out = self.destination
        if not out:
            return None
        with part("output"):
            record = {**data, "timings": WATCH.snapshot()} if timings else dict(data)
            if continuation is not None:
                record["continuation"] = continuation
            data["out"] = str(write_json(record, out))
        return data["out"]

    def write_continuation(self, data: dict, responses: Sequence) -> str | None:
        """Write a continuation's result with the timings and the record of its branches (what resumes)."""
        return self.write_json(data, continuation_record(responses), timings=True)

    def emit(self, data: dict, text: str) -> None:
        """Print the result: JSON (with the timings) if the settings say so, else ``text``."""
        emit(data, text, self.settings.json)

    def exit_code(self, partial: str | None, written: str | None, what: str, resumable: bool = True) -> int | None:
        """Say on stderr what an interruption kept and return its exit status (None: the result is complete).

        ``partial`` says why the result is partial, ``written`` where it went, ``what`` names its finished parts
        ("points", "frequencies"); 128 + the signal's number after a signal, else 1.
        """
        if not partial:
            signum = interrupt.requested()
            if signum is not None:  # the signal came after the last point: nothing is missing
                print(f"modelgen: {interrupt.signal_name(signum)} arrived after the computation had finished; "
                      "the result is complete", file=self.stream)
            return None
        if not resumable:
            where = f"written to {written}, marked partial" if written else "printed above, marked partial"
        else:
            where = (f"written to {written}, marked partial (go on with --resume {written})" if written
                     else "printed above, marked partial (with --out FILE it could be resumed)")
        print(f"modelgen: {partial}; the finished {what} are {where}", file=self.stream)
        signum = interrupt.requested()
        return interrupt.exit_code(signum) if signum is not None else 1
