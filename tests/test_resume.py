"""--resume refuses what another command made, and a complete file resumes to itself.

(That an interrupted run resumes to the uninterrupted result is shown on real
interrupted processes in test_faults.py and, bit for bit on the driver, in
test_records.py.)
"""

from __future__ import annotations

import json

import pytest

from modelgen.cli import main

SWEEP = ["sweep", "duffing", "--fmin", "0.1", "--fmax", "0.3", "--n", "6", "--settle-periods", "10",
         "--record-periods", "2", "--steps-per-period", "40"]
HB = ["hb", "duffing", "--omega-min", "0.8", "--omega-max", "1.2", "--harmonics", "3"]


@pytest.fixture
def sweep_file(tmp_path, capsys):
    path = tmp_path / "sweep.csv"
    assert main([*SWEEP, "--out", str(path)]) == 0
    capsys.readouterr()
    return path


def _refused(capsys, argv, *fragments):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("modelgen: error: cannot resume from") and err.count("\n") == 1, err
    for fragment in fragments:
        assert fragment in err, err


@pytest.mark.heavy
def test_other_settings_parameters_or_commands_are_refused(sweep_file, capsys, tmp_path):
    other = list(SWEEP)
    other[other.index("--n") + 1] = "7"
    _refused(capsys, [*other, "--resume", str(sweep_file)], "settings.n: 6 -> 7")
    _refused(capsys, [*SWEEP, "--set", "gamma=0.2", "--resume", str(sweep_file)], "parameters.gamma: 0.1 -> 0.2")
    _refused(capsys, [*SWEEP, "--direction", "up", "--resume", str(sweep_file)], "settings.direction")
    hb_file = tmp_path / "hb.json"
    assert main([*HB, "--out", str(hb_file)]) == 0
    capsys.readouterr()
    _refused(capsys, [*SWEEP, "--resume", str(hb_file)], "'modelgen hb'")


@pytest.mark.heavy
def test_files_that_cannot_be_resumed_are_refused(capsys, tmp_path):
    printed = tmp_path / "printed.json"
    assert main([*HB, "--json"]) == 0
    printed.write_text(capsys.readouterr().out)  # --json output has no continuation record
    _refused(capsys, [*HB, "--resume", str(printed)], "no continuation record")
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"branch": []}))
    _refused(capsys, [*HB, "--resume", str(bare)], "no provenance")
    assert main([*HB, "--resume", str(tmp_path / "missing.json")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_complete_file_resumes_to_itself(sweep_file, capsys):
    before = [line for line in sweep_file.read_text().splitlines() if not line.startswith("# provenance")]
    assert main([*SWEEP, "--resume", str(sweep_file)]) == 0
    after = [line for line in sweep_file.read_text().splitlines() if not line.startswith("# provenance")]
    assert after == before
