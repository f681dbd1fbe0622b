"""The runner below the command line, used from Python: resume files checked, results written, partial results
kept on a signal with the shell's exit status (the command line's own use is tested in test_cli, test_resume,
test_faults)."""

from __future__ import annotations

import io
import json
import os
import signal

import pytest

from modelgen import ModelgenError, load_model
from modelgen.analyses.hb import frequency_response
from modelgen.process import interrupt
from modelgen.records.results import response_data
from modelgen.runner import Run, RunSettings, check_suffix, continuation_partial, emit

SETTINGS = {"omega_min": 0.8, "omega_max": 1.2, "harmonics": 3}


@pytest.fixture(scope="module")
def duffing():
    return load_model("duffing")


def _hb(run: Run, model, progress=None):
    """The analysis of a short ``hb`` run through ``run``: the branch (resumed if the run has a file to go on
    from), its JSON written where the run says; returns (data, exit status)."""
    stored = run.continuation_branches()
    response = frequency_response(model, SETTINGS["omega_min"], SETTINGS["omega_max"], SETTINGS["harmonics"],
                                  progress=progress or run.progress, resume=stored[0][1] if stored else None)
    data = {**response_data(response), "partial": continuation_partial([response]),
            "provenance": run.provenance(model.kernel())}
    run.write_continuation(data, [response])
    return data, run.exit_code(data["partial"], data.get("out"), "points")


def test_a_continuation_from_python_writes_its_file_and_resumes_from_it(duffing, tmp_path):
    out = tmp_path / "hb.json"
    data, code = _hb(Run(RunSettings("hb", SETTINGS, reference="duffing", out=str(out), quiet=True), [duffing]),
                     duffing)
    assert code is None and data["partial"] is None and data["out"] == str(out)
    written = json.loads(out.read_text())
    assert written["provenance"]["settings"] == {"command": "hb", **SETTINGS}
    assert written["provenance"]["models"][0]["reference"] == "duffing"
    assert [k for k in written if k in ("timings", "continuation")] == ["timings", "continuation"]

    run = Run(RunSettings("hb", SETTINGS, reference="duffing", resume=str(out), quiet=True), [duffing])
    assert run.destination == str(out) and run.stored.path == out
    resumed, code = _hb(run, duffing)
    assert code is None and resumed["branch"] == data["branch"]  # a complete file resumes to itself
    assert json.loads(out.read_text())["provenance"]["resumed_from"] == str(out)


def test_a_file_of_other_settings_or_another_command_is_refused(duffing, tmp_path):
    out = tmp_path / "hb.json"
    _hb(Run(RunSettings("hb", SETTINGS, out=str(out), quiet=True), [duffing]), duffing)
    with pytest.raises(ModelgenError, match=r"cannot resume from .*settings\.harmonics: 3 -> 4"):
        Run(RunSettings("hb", {**SETTINGS, "harmonics": 4}, resume=str(out)), [duffing]).stored
    with pytest.raises(ModelgenError, match=r"it holds the result of 'modelgen hb', not of 'modelgen shoot'"):
        Run(RunSettings("shoot", SETTINGS, resume=str(out)), [duffing]).stored
    assert Run(RunSettings("hb", SETTINGS), [duffing]).stored is None


def test_a_signal_keeps_the_finished_points_and_the_partial_file_resumes_to_the_whole_branch(duffing, tmp_path,
                                                                                            capsys):
    reference, _ = _hb(Run(RunSettings("hb", SETTINGS, quiet=True), [duffing]), duffing)
    part = tmp_path / "part.json"

    def signal_after_three_points(points: int, value: float) -> None:
        if points == 3:
            os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C: the handler runs when os.kill returns

    before = signal.getsignal(signal.SIGINT)
    with Run(RunSettings("hb", SETTINGS, out=str(part), quiet=True), [duffing]) as run:
        assert interrupt.active()
        data, code = _hb(run, duffing, progress=signal_after_three_points)
    assert signal.getsignal(signal.SIGINT) is before and not interrupt.active()
    assert code == 130
    assert data["partial"].startswith("interrupted by SIGINT: the branch has ")
    assert 3 <= len(data["branch"]) < len(reference["branch"])
    assert data["branch"] == reference["branch"][:len(data["branch"])]
    err = capsys.readouterr().err
    assert err == (f"modelgen: {data['partial']}; the finished points are written to {part}, marked partial "
                   f"(go on with --resume {part})\n")
    assert json.loads(part.read_text())["partial"] == data["partial"]

    resumed, code = _hb(Run(RunSettings("hb", SETTINGS, resume=str(part), quiet=True), [duffing]), duffing)
    assert code is None and resumed["partial"] is None
    assert resumed["branch"] == reference["branch"]


def test_inside_the_command_line_s_handling_a_run_leaves_the_handlers_alone(duffing):
    with interrupt.handling():
        installed = signal.getsignal(signal.SIGINT)
        with Run(RunSettings("hb", SETTINGS), [duffing]):
            assert signal.getsignal(signal.SIGINT) is installed
        assert interrupt.active() and signal.getsignal(signal.SIGINT) is installed


def test_the_exit_status_without_a_signal_and_the_messages(duffing):
    stream = io.StringIO()
    run = Run(RunSettings("sweep", {}), [duffing], stream=stream)
    assert run.exit_code(None, None, "frequencies") is None and stream.getvalue() == ""
    assert run.exit_code("stopped", None, "frequencies") == 1
    assert run.exit_code("stopped", "a.csv", "rows", resumable=False) == 1
    assert stream.getvalue().splitlines() == [
        "modelgen: stopped; the finished frequencies are printed above, marked partial (with --out FILE it could "
        "be resumed)",
        "modelgen: stopped; the finished rows are written to a.csv, marked partial"]


def test_progress_is_quiet_off_a_terminal_or_when_asked(duffing):
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    shown, quiet, off = Terminal(), Terminal(), io.StringIO()
    for stream, settings in ((shown, RunSettings("hb")), (quiet, RunSettings("hb", quiet=True)),
                             (off, RunSettings("hb"))):
        run = Run(settings, [duffing], stream=stream)
        run.progress(4, 1.25)
        run.bar("sweep up")(1, 2, 1.0)
        run.end_line()
    assert shown.getvalue().startswith("\r[modelgen] continuation: 4 points, at 1.25   \rsweep up [")
    assert shown.getvalue().endswith("\n") and quiet.getvalue() == off.getvalue() == ""
    assert Run(RunSettings("hb", json=True), [duffing], stream=Terminal()).quiet


def test_suffixes_and_emit(capsys):
    check_suffix(None, (".json",), "--out")
    check_suffix("a.json", (".json",), "--out")
    with pytest.raises(ModelgenError, match=r"^--out must end in \.csv or \.json, got 'a\.npz'$"):
        check_suffix("a.npz", (".csv", ".json"), "--out")
    emit({"x": 1}, "text", as_json=False)
    emit({"x": 1}, "text", as_json=True)
    out = capsys.readouterr().out
    assert out.startswith("text\n{\n") and json.loads(out[5:])["timings"]["total"] >= 0
