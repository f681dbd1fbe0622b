"""Faults of long runs, in real processes: signals at a random moment, damaged and unwritable caches, a
failing or missing compiler, concurrent builds, sizes that cannot fit.

Each test runs ``python -m modelgen`` as a user or a batch system would and
checks the exit status, that stderr is one line per fault and never a
traceback, and the files left behind. The references are uninterrupted runs of
the same command: an interrupted file must hold exactly their first points,
and its resumed run exactly their result. (Before these features: Ctrl-C left
no file, a truncated library ended the process with a bus error, CC=false said
"(no message)" and H = 100000 ended in "internal error: MemoryError".)
"""

from __future__ import annotations

import json
import os
import pty
import random
import re
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from modelgen.numeric.codegen import find_compiler

REPO = Path(__file__).resolve().parents[1]
needs_compiler = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    env.update(extra)
    return env


def modelgen(*argv: str, cwd: Path, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "modelgen", *argv], cwd=cwd, env=env or _env(),
                          capture_output=True, text=True, timeout=timeout)


def interrupted_at_random(argv: list[str], cwd: Path, signum: int, progress: str, low: int, high: int,
                          env: dict | None = None) -> tuple[int, str, str, int]:
    """Run with stderr on a terminal, and when the progress display has shown a random number k in
    [low, high) of finished points, send ``signum`` to the whole process group (as Ctrl-C or a batch
    system does). Returns (exit status, stdout, stderr, k)."""
    k = random.randrange(low, high)
    master, slave = pty.openpty()
    process = subprocess.Popen([sys.executable, "-m", "modelgen", *argv], cwd=cwd, env=env or _env(),
                               stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL, text=True,
                               start_new_session=True)
    os.close(slave)
    seen, sent, deadline = b"", False, time.monotonic() + 300
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 0.05)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the process closed the terminal: it has ended
                break
            if not chunk:
                break
            seen += chunk
        if not sent and len(re.findall(progress.encode(), seen)) >= k:
            time.sleep(random.uniform(0, 0.02))  # somewhere inside the next point
            os.killpg(process.pid, signum)
            sent = True
    out = process.stdout.read()
    process.wait(timeout=60)
    os.close(master)
    assert sent, f"the run ended before {k} points were shown: {seen.decode(errors='replace')[-300:]}"
    return process.returncode, out, seen.decode(errors="replace").replace("\r", "\n"), k


def _assert_no_traceback(err: str) -> None:
    assert "Traceback" not in err and "internal error" not in err, err


def _csv_rows(path: Path) -> dict[str, list[str]]:
    rows: dict[str, list[str]] = {}
    for line in path.read_text().splitlines():
        if not line.startswith("#") and not line.startswith("direction"):
            rows.setdefault(line.split(",", 1)[0], []).append(line)
    return rows


def _without_provenance(path: Path) -> dict:
    data = json.loads(path.read_text())
    data.pop("provenance")
    data.pop("out", None)
    data.pop("timings", None)  # seconds: never the same twice
    return data


# --------------------------------------------------------------------------- interruption and resume

# duffing, few settling periods (so each frequency depends strongly on the state carried from the previous
# one) and many steps (about 5 ms per frequency): up and down on two cores
SWEEP = ["sweep", "duffing", "--fmin", "0.05", "--fmax", "0.4", "--n", "300", "--settle-periods", "3",
         "--record-periods", "2", "--steps-per-period", "13000"]


@pytest.mark.heavy
@needs_compiler
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sweep_interrupted_at_a_random_moment_keeps_every_finished_frequency_and_resumes(tmp_path, signum):
    reference = tmp_path / "reference.csv"
    assert modelgen(*SWEEP, "--out", str(reference), cwd=tmp_path).returncode == 0
    expected = _csv_rows(reference)

    part = tmp_path / "part.csv"
    code, out, err, k = interrupted_at_random([*SWEEP, "--out", str(part)], tmp_path, signum,
                                              r"\d+/300 at", 5, 250)
    _assert_no_traceback(err)  # the forked down sweep gets the signal too
    assert code == 128 + signum, (k, err[-500:])
    assert f"--resume {part}" in err.strip().splitlines()[-1]
    text, name = part.read_text(), signal.Signals(signum).name
    assert f"# partial: interrupted by {name}" in text and f"partial: interrupted by {name}" in out
    rows = _csv_rows(part)
    assert set(rows) == {"up", "down"}
    assert len(rows["up"]) >= k, (k, len(rows["up"]))
    # every finished frequency, exactly as the uninterrupted run has it (on a busy machine one direction may
    # finish before the signal: the other is then the partial one)
    for direction, kept in rows.items():
        assert 0 < len(kept) <= 300 and kept == expected[direction][:len(kept)], direction
    assert min(len(kept) for kept in rows.values()) < 300

    resumed = modelgen(*SWEEP, "--resume", str(part), cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "partial" not in part.read_text()
    assert _csv_rows(part) == expected


# period 1 -> 2 -> 4 by branch switching: the interruption may fall in any of five branches
SHOOT = ["shoot", "clearance-oscillator", "--set", "Fa=0.6", "--set", "Fm=0.2", "--omega-min", "1.0",
         "--omega-max", "2.2", "--steps-per-period", "200", "--ds-max", "0.01"]
HB = ["hb", "duffing", "--omega-min", "0.5", "--omega-max", "2.5", "--harmonics", "7", "--ds-max", "0.005"]


def _prefix_of(partial: list, complete: list) -> bool:
    return len(partial) <= len(complete) and partial == complete[:len(partial)]


@pytest.mark.heavy
@needs_compiler
# SHOOT shows about 1200 points in five branches (155, 405, 337, 237 and 72, their start points not shown): a
# signal after up to 1180 of them can fall in the last one, and never after the run has ended; HB shows 701
@pytest.mark.parametrize("argv, signum, high", [(SHOOT, signal.SIGTERM, 1180), (HB, signal.SIGINT, 690)],
                         ids=["shoot-SIGTERM", "hb-SIGINT"])
def test_continuation_interrupted_at_a_random_moment_keeps_its_branch_and_resumes(tmp_path, argv, signum, high):
    reference = tmp_path / "reference.json"
    assert modelgen(*argv, "--out", str(reference), cwd=tmp_path).returncode == 0
    expected = _without_provenance(reference)

    part = tmp_path / "part.json"
    code, out, err, k = interrupted_at_random([*argv, "--out", str(part)], tmp_path, signum,
                                              r"continuation: \d+ points", 3, high)
    _assert_no_traceback(err)
    assert code == 128 + signum, (k, err[-500:])
    kept = _without_provenance(part)
    name = signal.Signals(signum).name
    assert kept["partial"].startswith(f"interrupted by {name}") and f"partial: interrupted by {name}" in out
    branches = [kept] + kept.get("switched_branches", [])
    references = [expected] + expected.get("switched_branches", [])
    assert sum(len(b["branch"]) for b in branches) >= k - len(branches)  # start points are not shown
    for got, want in zip(branches, references):  # the points and located events so far, as uninterrupted
        for key in ("branch", "folds", "bifurcations"):
            assert _prefix_of(got[key], want[key]), key
    assert [b["status"] for b in branches][-1] == "interrupted"

    resumed = modelgen(*argv, "--resume", str(part), cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    done = _without_provenance(part)
    for data in (done, expected):
        data.pop("partial")
    assert done == expected


@pytest.mark.heavy
@needs_compiler
def test_a_signal_before_the_first_point_ends_in_one_line_and_writes_nothing(tmp_path):
    # a fresh cache and a compiler that takes 5 s to start: the signal comes while deriving or compiling
    slow = tmp_path / "slow-cc"
    slow.write_text(f"#!/bin/sh\nsleep 5\nexec {find_compiler()} \"$@\"\n")
    slow.chmod(0o755)
    env = _env(MODELGEN_CACHE_DIR=str(tmp_path / "cache"), CC=str(slow))
    process = subprocess.Popen([sys.executable, "-m", "modelgen", *HB, "--out", "x.json"], cwd=tmp_path, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.2)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert err.strip().splitlines()[-1] == \
        "modelgen: interrupted by SIGINT before anything finished was written"
    _assert_no_traceback(err)
    assert not (tmp_path / "x.json").exists()


MAP = ["map", "duffing", "--grid", "gamma=0.05:0.3:10", "--fmin", "0.1", "--fmax", "0.3", "--method", "hb",
       "--harmonics", "5", "--workers", "2"]


@pytest.mark.heavy
@needs_compiler
def test_map_interrupted_at_a_random_moment_keeps_its_finished_grid_points(tmp_path):
    from modelgen.analyses.maps import MapSettings, map_tasks, parse_grid, run_task
    from modelgen.records.results import read_result

    nc, table = tmp_path / "map.nc", tmp_path / "map.csv"
    code, out, err, k = interrupted_at_random([*MAP, "--out", str(nc), "--csv", str(table)], tmp_path,
                                              signal.SIGINT, r"\d+/10 grid", 1, 6)
    _assert_no_traceback(err)  # the workers ignore Ctrl-C: only the client decides
    assert code == 130, (k, err[-800:])
    stored = read_result(nc)
    assert stored.partial.startswith("interrupted by SIGINT: ")
    assert stored.provenance["settings"]["command"] == "map" and stored.provenance["models"][0]["name"] == "duffing"
    assert "# partial: interrupted by SIGINT" in table.read_text()
    status = stored.data["status"]
    done = [i for i, s in enumerate(status) if s == "ok"]
    assert len(done) >= k and set(status) <= {"ok", "not run"} and "not run" in status, status
    tasks = map_tasks("duffing", [parse_grid("gamma=0.05:0.3:10")], None, None,
                      MapSettings(0.1, 0.3, method="hb", harmonics=5))
    for i in done[:2]:  # each finished grid point as its task computes it alone
        expected = run_task(tasks[i])
        assert stored.data["fold_hz"][i][:len(expected["fold_hz"])] == expected["fold_hz"]


# --------------------------------------------------------------------------- the cache


SMALL = ["sweep", "duffing", "--fmin", "0.1", "--fmax", "0.3", "--n", "8", "--settle-periods", "20",
         "--record-periods", "2", "--json"]


def _sweep_values(out: str) -> dict:
    data = json.loads(out)
    return data["branches"]


@pytest.mark.heavy
@needs_compiler
def test_damaged_cache_is_rebuilt_with_warnings_not_a_crash(tmp_path):
    env = _env(MODELGEN_CACHE_DIR=str(tmp_path / "cache"))
    first = modelgen(*SMALL, cwd=tmp_path, env=env)
    assert first.returncode == 0, first.stderr
    (library,) = (tmp_path / "cache").glob("libduffing_k-*.so")
    (model,) = (tmp_path / "cache" / "models").glob("*-casadi.json")
    library.write_bytes(library.read_bytes()[:20000])  # truncated, as after a full disk: a bus error before
    text = model.read_text()
    model.write_text(text[: len(text) // 2])
    second = modelgen(*SMALL, cwd=tmp_path, env=env)
    assert second.returncode == 0, second.stderr
    _assert_no_traceback(second.stderr)
    warnings = second.stderr.strip().splitlines()
    assert len(warnings) == 2 and all(w.startswith("warning: ") for w in warnings), warnings
    assert any(library.name in w and "rebuilding" in w for w in warnings)
    assert any(model.name in w and "deriving it again" in w for w in warnings)
    assert _sweep_values(second.stdout) == _sweep_values(first.stdout)
    third = modelgen(*SMALL, cwd=tmp_path, env=env)
    assert third.returncode == 0 and third.stderr == "", "the cache was not repaired"


@pytest.mark.heavy
@needs_compiler
def test_unwritable_cache_directory_falls_back_to_a_temporary_one(tmp_path):
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("")  # below a file no directory can be made, not even by root
    result = modelgen(*SMALL, cwd=tmp_path, env=_env(MODELGEN_CACHE_DIR=str(blocker / "cache")))
    assert result.returncode == 0, result.stderr
    (warning,) = result.stderr.strip().splitlines()
    assert warning.startswith(f"warning: the cache directory {blocker / 'cache'} cannot be written")
    fallback = Path(re.search(r"using (\S+) for this run", warning).group(1))
    assert not fallback.exists(), "the temporary cache was left behind"
    assert json.loads(result.stdout)["branches"]["up"]["points"] == 8


@pytest.mark.heavy
def test_failing_compiler_says_which_and_how(tmp_path):
    false = shutil.which("false")
    result = modelgen(*SMALL, cwd=tmp_path, env=_env(CC=false, MODELGEN_CACHE_DIR=str(tmp_path / "cache")))
    assert result.returncode == 2
    assert result.stderr == (f"modelgen: error: compiling duffing_k.c failed: the compiler {false} exited with "
                             "status 1 and printed nothing\n")


def test_no_compiler_runs_on_the_virtual_machine_and_says_so(tmp_path):
    empty = tmp_path / "bin"
    empty.mkdir()
    env = _env(PATH=str(empty))
    env.pop("CC", None)
    argv = ["simulate", "duffing", "--fm", "0.15", "--settle-periods", "5", "--record-periods", "1",
            "--steps-per-period", "40", "--json"]
    result = modelgen(*argv, cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stderr
    (warning,) = result.stderr.strip().splitlines()
    assert warning.startswith("warning: no C compiler found") and "virtual machine" in warning
    data = json.loads(result.stdout)
    assert data["provenance"]["numerics"]["backend"] == "virtual machine"
    if find_compiler() is not None:
        compiled = json.loads(modelgen(*argv, cwd=tmp_path).stdout)
        assert compiled["provenance"]["numerics"]["backend"] == "compiled C"
        for key in ("u_max", "u_min"):
            assert data[key] == pytest.approx(compiled[key], rel=1e-10)


@pytest.mark.heavy
@needs_compiler
def test_two_processes_building_the_same_model_at_once_both_succeed_and_compile_once(tmp_path):
    log = tmp_path / "compiles.log"
    wrapper = tmp_path / "cc"
    wrapper.write_text(f"#!/bin/sh\ncase \"$*\" in *-o*) echo \"$*\" >> {log};; esac\nexec {find_compiler()} \"$@\"\n")
    wrapper.chmod(0o755)
    env = _env(CC=str(wrapper), MODELGEN_CACHE_DIR=str(tmp_path / "cache"))
    processes = [subprocess.Popen([sys.executable, "-m", "modelgen", *SMALL], cwd=tmp_path, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [(*p.communicate(timeout=300), p.returncode) for p in processes]
    for out, err, code in results:
        assert code == 0 and err == "", err
    assert _sweep_values(results[0][0]) == _sweep_values(results[1][0])
    builds = [line for line in log.read_text().splitlines() if "duffing_k.c" in line]
    assert len(builds) == 1, builds
    (library,) = (tmp_path / "cache").glob("libduffing_k-*.so")
    assert library.with_name(library.name + ".sha256").exists()


# --------------------------------------------------------------------------- sizes


@pytest.mark.heavy
def test_sizes_that_cannot_fit_are_refused_before_anything_is_allocated(tmp_path):
    for argv, fragment in (
            (["hb", "duffing", "--harmonics", "100000", "--omega-min", "0.5", "--omega-max", "2"], "at most H ="),
            (["shoot", "duffing", "--segments", "1000000", "--steps-per-period", "1000000", "--omega-min", "0.5",
              "--omega-max", "2"], "1000000 segment(s)")):
        start = time.monotonic()
        result = modelgen(*argv, cwd=tmp_path)
        assert result.returncode == 2
        (line,) = result.stderr.strip().splitlines()
        assert line.startswith("modelgen: error: ") and "needs about" in line and "available" in line, line
        assert fragment in line
        assert time.monotonic() - start < 30
