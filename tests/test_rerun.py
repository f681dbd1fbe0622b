"""``modelgen rerun FILE``: the recorded command run again in a new process, every value compared.

A rerun must say "reproduces" for an untouched result (same machine, same
library: equal to the last bit), "does NOT reproduce" with the value when the
file was changed, compare a partial file with the beginning of the complete
rerun, and refuse a file without provenance in one line.
"""

from __future__ import annotations

import json

import pytest

from modelgen.cli import main

from test_resume import SWEEP, sweep_file  # noqa: F401 (a fixture)


def _rerun(capsys, path) -> tuple[int, list[str]]:
    code = main(["rerun", str(path)])
    captured = capsys.readouterr()
    assert captured.err == ""
    return code, captured.out.strip().splitlines()


@pytest.mark.heavy
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_an_untouched_result_reproduces(tmp_path, capsys, suffix):
    out = tmp_path / f"sweep{suffix}"
    assert main([*SWEEP, "--out", str(out), "--plot", str(tmp_path / "p.png")]) == 0
    (tmp_path / "p.png").unlink()
    capsys.readouterr()
    code, lines = _rerun(capsys, out)
    assert code == 0, lines
    assert lines[1].startswith("provenance: unchanged")
    assert lines[-1].startswith("reproduces:") and "largest relative difference 0" in lines[-1]
    assert not (tmp_path / "p.png").exists(), "the rerun drew the plot again"


def test_a_changed_value_does_not_reproduce(tmp_path, capsys):
    out = tmp_path / "sweep.json"
    assert main([*SWEEP, "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    data["branches"]["down"]["x_rms"][2] *= 1.001
    out.write_text(json.dumps(data))
    capsys.readouterr()
    code, lines = _rerun(capsys, out)
    assert code == 1
    assert lines[-1].startswith("does NOT reproduce: 1 of") and "branches.down.x_rms[2]" in lines[-1]


def test_a_changed_setting_shows_in_the_provenance(tmp_path, capsys):
    out = tmp_path / "sweep.json"
    assert main([*SWEEP, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)  # a result printed by --json and saved by the user
    data["provenance"]["versions"]["numpy"] = "0.0"
    out.write_text(json.dumps(data))
    code, lines = _rerun(capsys, out)
    assert code == 0 and "versions.numpy: '0.0' -> " in lines[1]


@pytest.mark.heavy
def test_a_partial_result_is_compared_with_the_beginning_of_the_rerun(tmp_path, capsys):
    out = tmp_path / "sweep.json"
    assert main([*SWEEP, "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    for branch in data["branches"].values():  # as an interruption after three frequencies leaves it
        for key, value in list(branch.items()):
            if isinstance(value, list):
                branch[key] = value[:3]
        branch.update(points=3, interrupted="interrupted by SIGINT")
    data["partial"] = "interrupted by SIGINT: up 3 of 6 frequencies, down 3 of 6 frequencies"
    out.write_text(json.dumps(data))
    capsys.readouterr()
    code, lines = _rerun(capsys, out)
    assert code == 0, lines
    assert any(line.startswith("the file is partial") for line in lines)
    data["branches"]["up"]["x_max"][1] += 0.01
    out.write_text(json.dumps(data))
    code, lines = _rerun(capsys, out)
    assert code == 1 and "branches.up.x_max[1]" in lines[-1]


def test_a_file_without_provenance_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "old.json"
    out.write_text(json.dumps({"model": "duffing", "branches": {}}))
    assert main(["rerun", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("modelgen: error:") and "no provenance" in err and err.count("\n") == 1


def test_a_resumed_result_is_rerun_into_the_same_kind_of_file(sweep_file, capsys):  # noqa: F811
    # the recorded command is '... --resume FILE' (no --out): the rerun must write a CSV too, not compare
    # the full-precision --json output with the CSV's ten digits
    assert main([*SWEEP, "--resume", str(sweep_file)]) == 0
    capsys.readouterr()
    code, lines = _rerun(capsys, sweep_file)
    assert code == 0 and lines[0].endswith(f"--resume {sweep_file}")
    assert "largest relative difference 0" in lines[-1], lines
