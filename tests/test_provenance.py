"""Every result says how it was made: JSON, the header of a CSV, NPZ, for every command that writes results.

References: the model's own derivation key and parameter values, the compiler
that codegen finds and its flags, the command line given; two results made
differently must be told apart by their provenance.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import modelgen
from modelgen.cli import main
from modelgen.numeric.codegen import COMPILE_FLAGS, compiler_identity, find_compiler
from modelgen.pipeline import load_model
from modelgen.records.provenance import differences, equations_hash
from modelgen.records.results import read_result
from modelgen.solvers.lapack import PARALLEL, _threads

REPO = Path(__file__).resolve().parents[1]
PENDULUM = str(REPO / "modelgen" / "examples" / "pendulum_lagrangian.py")
SWEEP = ["sweep", "duffing", "--set", "gamma=0.2", "--fmin", "0.1", "--fmax", "0.3", "--n", "5",
         "--settle-periods", "10", "--record-periods", "2", "--steps-per-period", "40"]


def _check(provenance: dict, argv: list[str], model, settings: dict) -> None:
    assert provenance["modelgen_version"] == modelgen.__version__
    (record,) = provenance["models"]
    assert record["name"] == model.name and record["equations_hash"] == model.derivation_key
    assert record["parameters"] == {p.name: model.values[p.name] for p in model.values.table}
    assert settings.items() <= provenance["settings"].items()
    assert provenance["command"] == ["modelgen", *argv]
    numerics = provenance["numerics"]
    # the threads of large factorisations, whose rounding reaches a branch's last digits
    assert (numerics["factorisation_threads"], numerics["parallel_from_unknowns"]) == (_threads(), PARALLEL)
    if find_compiler() is None:
        assert numerics["backend"] == "virtual machine" and "compiler" not in numerics
    else:
        assert numerics["backend"] == "compiled C" and numerics["compiler"] == find_compiler()
        assert numerics["compiler_version"] == compiler_identity(find_compiler())
        assert numerics["flags"] == list(COMPILE_FLAGS)


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_sweep_files_carry_provenance(tmp_path, capsys, suffix):
    out = tmp_path / f"sweep{suffix}"
    argv = [*SWEEP, "--out", str(out)]
    assert main(argv) == 0
    stored = read_result(out)
    assert stored.partial is None
    _check(stored.provenance, argv, load_model("duffing", {"gamma": 0.2}),
           {"command": "sweep", "n": 5, "settle_periods": 10, "steps_per_period": 40, "direction": "both"})
    if suffix == ".csv":
        header = [line for line in out.read_text().splitlines() if line.startswith("#")]
        assert header[-1].startswith("# provenance: {") and json.loads(header[-1][len("# provenance: "):])


@pytest.mark.heavy
def test_continuation_and_other_results_carry_provenance(tmp_path, capsys):
    duffing = load_model("duffing")
    runs = {
        "hb": (["hb", "duffing", "--omega-min", "0.8", "--omega-max", "1.2", "--harmonics", "3",
                "--out", str(tmp_path / "hb.json")], tmp_path / "hb.json", {"harmonics": 3, "samples": 14}),
        "shoot": (["shoot", "duffing", "--omega-min", "0.8", "--omega-max", "1.2", "--steps-per-period", "50",
                   "--out", str(tmp_path / "shoot.json")], tmp_path / "shoot.json", {"steps_per_period": 50}),
        "simulate": (["simulate", "duffing", "--fm", "0.15", "--settle-periods", "5", "--record-periods", "1",
                      "--out", str(tmp_path / "sim.npz")], tmp_path / "sim.npz", {"settle_periods": 5}),
    }
    for command, (argv, path, settings) in runs.items():
        assert main(argv) == 0, command
        _check(read_result(path).provenance, argv, duffing, {"command": command, **settings})
    capsys.readouterr()
    for command in ("static", "modes"):
        assert main([command, "spur-pair", "--json"]) == 0
        provenance = json.loads(capsys.readouterr().out)["provenance"]
        assert provenance["models"][0]["name"] == "spur-pair"
        assert provenance["numerics"]["backend"] == "virtual machine"  # statics and modes run on it


@pytest.mark.heavy
def test_loadshare_rows_carry_provenance_of_every_case(tmp_path, capsys):
    out = tmp_path / "rows.csv"
    argv = ["loadshare", "double-mesh-helical", "--fm", "550", "--settle-periods", "20", "--record-periods", "2",
            "--out", str(out)]
    assert main(argv) == 0
    stored = read_result(out)
    names = [m["name"] for m in stored.provenance["models"]]
    assert names == ["double-mesh-helical-I", "double-mesh-helical-II"]
    assert [m["parameters"]["case"] for m in stored.provenance["models"]] == ["I", "II"]
    assert len(stored.data["rows"]) == 4 and stored.data["rows"][0]["case"] == "I"


@pytest.mark.heavy
def test_results_made_differently_are_told_apart(tmp_path, capsys):
    paths = []
    for gamma in ("0.2", "0.3"):
        paths.append(tmp_path / f"g{gamma}.json")
        argv = [*SWEEP, "--out", str(paths[-1])]
        argv[argv.index("gamma=0.2")] = f"gamma={gamma}"
        assert main(argv) == 0
    a, b = (read_result(p).provenance for p in paths)
    changed = differences(a, b)
    assert "models[0].parameters.gamma: 0.2 -> 0.3" in changed
    same = differences(a, a | {"created": "another time", "cwd": "/elsewhere"})
    assert same == []


@pytest.mark.heavy
def test_a_python_model_is_identified_by_its_derivation_key(tmp_path):
    """A .py model is keyed by its file's content (and what it imports from modelgen), like a built-in by its
    name: fresh processes at other parameter values give the same key, another model another one."""
    script = ("import sys; from modelgen.pipeline import load_model; from modelgen.records.provenance import equations_hash;"
              f"print(*equations_hash(load_model({PENDULUM!r}, dict(F=float(sys.argv[1])))))")
    runs = [subprocess.run([sys.executable, "-c", script, f], capture_output=True, text=True, cwd=REPO,
                           env={"PYTHONPATH": str(REPO), "PATH": "", "MODELGEN_CACHE_DIR": str(tmp_path)},
                           timeout=300) for f in ("0.1", "0.4")]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    # parameter values are inputs of the functions: the same equations, the same hash, in fresh processes
    assert runs[0].stdout == runs[1].stdout
    key, kind = runs[0].stdout.split(" ", 1)
    assert kind.strip() == "derivation key"
    assert key != equations_hash(load_model("duffing"))[0]


def test_a_model_without_a_derivation_key_is_identified_by_its_serialised_functions():
    """A Lagrangian built in the caller's process has no file to key it: its equations' hash is that of the
    serialised CasADi functions, the same at other parameter values, another for other equations."""
    from modelgen.pipeline import Model, definition_from_lagrangian

    def hashed(name: str, **values) -> tuple[str, str]:
        definition = definition_from_lagrangian(load_model(name).spec)
        assert definition.cache_identity is None
        return equations_hash(Model(definition, definition.table.resolve(values)))

    key, kind = hashed("duffing", F=0.1)
    assert kind == "sha256 of the serialised CasADi functions" and len(key) == 24
    assert hashed("duffing", F=0.4) == (key, kind)
    assert hashed("clearance-oscillator")[0] != key
