"""C generation, compilation cache, fallback without a compiler, the stand-alone example.

References: byte equality across runs and processes (determinism), file
modification times and compiler invocations (cache), a Python RK4 of the SymPy
equations (stand-alone example), the committed files under generated/.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from modelgen.process.errors import BuildError
from modelgen.numeric import codegen
from modelgen.numeric.casadi_model import all_function_names, build_casadi_model
from modelgen.numeric.codegen import (
    COMPILE_FLAGS,
    build_key,
    compile_library,
    find_compiler,
    generate_source,
    load_compiled,
)

from oracles import sympy_accelerations

REPO = Path(__file__).resolve().parents[1]

HASH_SCRIPT = """
import hashlib, json, sys
from modelgen.pipeline import load_model
from modelgen.numeric.codegen import generate_source
reference, case = sys.argv[1], sys.argv[2]
model = load_model(reference, {"case": case} if case else {})
files = generate_source(model.casadi).files
print(json.dumps({name: hashlib.sha256(content).hexdigest() for name, content in files.items()}))
"""


def digests(files) -> dict[str, str]:
    return {name: hashlib.sha256(content).hexdigest() for name, content in files.items()}


def _other_seed(*avoid: str) -> list[str]:
    current = os.environ.get("PYTHONHASHSEED")
    seeds = [s for s in ("1", "2", "31337", "4242") if s != current and s not in avoid]
    return seeds


@pytest.fixture(scope="module")
def hash_runs():
    """Fresh processes (different PYTHONHASHSEED) deriving and generating from scratch, started together."""
    seeds = _other_seed()
    jobs = {
        ("spur-pair", seeds[0]): ("spur-pair", ""),
        ("spur-pair", seeds[1]): ("spur-pair", ""),
        ("double-mesh-helical", seeds[2]): ("double-mesh-helical", "I"),
    }
    processes = {}
    for key, (reference, case) in jobs.items():
        env = dict(os.environ, PYTHONHASHSEED=key[1])
        processes[key] = subprocess.Popen(
            [sys.executable, "-c", HASH_SCRIPT, reference, case],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=REPO,
        )
    results = {}

    def result(key):
        if key not in results:
            out, err = processes[key].communicate(timeout=300)
            assert processes[key].returncode == 0, err
            results[key] = json.loads(out)
        return results[key]

    yield result, list(jobs)
    for process in processes.values():
        if process.poll() is None:
            process.kill()
            process.wait()


# --------------------------------------------------------------------------- determinism


def test_generation_is_deterministic_in_process(spur_pair, seed_case_1):
    for model in (spur_pair, seed_case_1):
        first = generate_source(model.casadi).files
        second = generate_source(model.casadi).files
        assert first == second
        # a new SX graph of the same reduced model gives the same bytes too
        rebuilt = generate_source(build_casadi_model(model.reduced, model.name)).files
        assert rebuilt == first


def test_generation_is_deterministic_across_hash_seeds(hash_runs, spur_pair):
    result, keys = hash_runs
    spur = [result(k) for k in keys if k[0] == "spur-pair"]
    assert spur[0] == spur[1]
    assert spur[0] == digests(generate_source(spur_pair.casadi).files)
    assert sorted(spur[0]) == ["Makefile", "main.c", "model_info.h", "spur_pair.c", "spur_pair.h"]


def test_seed_generation_is_deterministic_across_hash_seeds(hash_runs, seed_case_1):
    result, keys = hash_runs
    (key,) = [k for k in keys if k[0] == "double-mesh-helical"]
    assert result(key) == digests(generate_source(seed_case_1.casadi).files)


# --------------------------------------------------------------------------- contents


def test_generated_files_describe_the_model(seed_case_1):
    cm = seed_case_1.casadi
    files = generate_source(cm).files
    source = files[f"{cm.c_name}.c"].decode()
    header = files[f"{cm.c_name}.h"].decode()
    for name in all_function_names(cm):
        assert re.search(rf"\b{name}\(", source), name
        assert re.search(rf"\b{name}\(", header), name
    for name in ("main.c", "Makefile"):
        assert "@" not in files[name].decode().replace("$@", ""), f"unreplaced placeholder in {name}"
    info = files["model_info.h"].decode()
    # 6 physical coordinates minus 1 rigid-body rotation: 5 degrees of freedom, 10 states
    assert "#define MODEL_N_STATES 10" in info
    assert f"#define MODEL_N_PARAMS {1 + len(seed_case_1.spec.parameters)}" in info
    names = re.search(r"model_parameter_names\[\] = \{(.*)\};", info).group(1)
    assert [n.strip().strip('"') for n in names.split(",")] == ["Omega"] + [s.name for s in seed_case_1.spec.parameters]
    defaults = re.search(r"model_parameter_defaults\[\] = \{(.*)\};", info).group(1)
    values = [float(v) for v in defaults.split(",")]
    assert values[1:] == [seed_case_1.spec.parameter_values[s.name] for s in seed_case_1.spec.parameters]


def test_write_and_stale_files(spur_pair, tmp_path):
    generated = generate_source(spur_pair.casadi)
    written = generated.write(tmp_path / "out")
    assert sorted(p.name for p in written) == sorted(generated.files)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(generated.files), "temporary files left"
    assert generated.stale_files(tmp_path / "out") == []
    (tmp_path / "out" / "model_info.h").write_bytes(b"/* changed */\n")
    (tmp_path / "out" / "Makefile").unlink()
    assert sorted(generated.stale_files(tmp_path / "out")) == ["Makefile", "model_info.h"]
    assert sorted(generated.stale_files(tmp_path / "nowhere")) == sorted(generated.files)


def test_written_files_have_ordinary_permissions(spur_pair, tmp_path):
    """Generated sources are ordinary files: mode 0666 minus the umask, like any file the user writes."""
    umask = os.umask(0)
    os.umask(umask)
    for path in generate_source(spur_pair.casadi).write(tmp_path):
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask, f"{path.name}: mode {path.stat().st_mode & 0o777:o}"


# --------------------------------------------------------------------------- cache


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    directory = tmp_path / "cache"
    monkeypatch.setenv("MODELGEN_CACHE_DIR", str(directory))
    return directory


@pytest.fixture
def compiler_calls(monkeypatch):
    """Record every compiler invocation (a command with -o) that codegen makes."""
    calls = []
    real_run = subprocess.run

    def run(command, *args, **kwargs):
        if isinstance(command, (list, tuple)) and "-o" in command:
            calls.append(list(command))
        return real_run(command, *args, **kwargs)

    monkeypatch.setattr(subprocess, "run", run)  # codegen imports it where it compiles
    return calls


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_cache_reuses_the_library_and_keys_on_flags(spur_pair, fresh_cache, compiler_calls):
    generated = generate_source(spur_pair.casadi)
    library = compile_library(generated)
    assert len(compiler_calls) == 1
    assert library.parent == fresh_cache and library.exists()
    kept = {"compilers.json", "models"}  # the compiler's identity, the derivation cache (a model's scales)
    assert sorted(p.name for p in fresh_cache.iterdir() if not p.name.endswith(".lock") and p.name not in kept) \
        == [library.name, library.name + ".sha256"], "temporary files left in the cache"
    mtime = library.stat().st_mtime_ns

    again = compile_library(generate_source(spur_pair.casadi))
    assert again == library
    assert library.stat().st_mtime_ns == mtime
    assert len(compiler_calls) == 1, "the cached library was compiled again"

    loaded = load_compiled(spur_pair.casadi)
    assert loaded.backend == "c" and loaded.library == library
    assert len(compiler_calls) == 1

    compiler = find_compiler()
    source = generated.files[generated.source_name]
    key = build_key(source, compiler, COMPILE_FLAGS)
    assert key in library.name
    assert build_key(source, compiler, COMPILE_FLAGS) == key
    assert build_key(source, compiler, ("-O1", "-fPIC", "-shared")) != key
    assert build_key(source, compiler, COMPILE_FLAGS + ("-g",)) != key
    assert build_key(source + b"\n", compiler, COMPILE_FLAGS) != key

    other_flags = ("-O0", "-fPIC", "-shared")
    other = compile_library(generated, other_flags)
    assert other != library and other.exists()
    assert len(compiler_calls) == 2 and "-O0" in compiler_calls[-1]
    assert library.stat().st_mtime_ns == mtime

    # both libraries compute the same thing as the CasADi graph
    rng = np.random.default_rng(0)
    vm = spur_pair.vm()
    slow = load_compiled(spur_pair.casadi, other_flags)
    assert slow.library == other
    for _ in range(3):
        p = spur_pair.casadi.parameter_vector(rng.uniform(0.5, 2.0))
        x = rng.normal(size=2) * 3
        t = rng.uniform(0, 10)
        for role in ("rhs", "jac_x", "jac_p", "outputs"):
            expected = vm.evaluate(role, t, x, p)
            np.testing.assert_allclose(loaded.evaluate(role, t, x, p), expected, rtol=1e-13, atol=1e-300)
            np.testing.assert_allclose(slow.evaluate(role, t, x, p), expected, rtol=1e-13, atol=1e-300)


def test_failing_compiler_raises_build_error(spur_pair, fresh_cache):
    false = shutil.which("false")
    if false is None:
        pytest.skip("no 'false' program")
    with pytest.raises(BuildError) as info:
        compile_library(generate_source(spur_pair.casadi), compiler=false)
    message = str(info.value)
    assert "spur_pair.c" in message and "\n" not in message
    # what failed and how: the compiler, its non-zero exit status, and that it said nothing
    assert false in message and "exited with status 1" in message and "printed nothing" in message
    assert not any(fresh_cache.glob("*.so")), "a failed build left a library in the cache"


def test_failing_compiler_message_quotes_its_first_line(spur_pair, fresh_cache, tmp_path):
    loud = tmp_path / "loudcc"
    loud.write_text("#!/bin/sh\necho 'fatal: out of licences' >&2\necho 'second line' >&2\nexit 4\n")
    loud.chmod(0o755)
    with pytest.raises(BuildError, match=r"exited with status 4: fatal: out of licences$"):
        compile_library(generate_source(spur_pair.casadi), compiler=str(loud))


def test_compiler_that_writes_nothing_is_an_error(spur_pair, fresh_cache):
    true = shutil.which("true")
    if true is None:
        pytest.skip("no 'true' program")
    with pytest.raises(BuildError, match="exited with status 0 but wrote no library"):
        compile_library(generate_source(spur_pair.casadi), compiler=true)


# --------------------------------------------------------------------------- damaged cache


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
@pytest.mark.parametrize("damage", ["truncate", "flip", "no checksum"])
def test_damaged_library_is_rebuilt_once_with_a_warning(spur_pair, fresh_cache, compiler_calls, damage):
    generated = generate_source(spur_pair.casadi)
    library = compile_library(generated)
    original = library.read_bytes()
    if damage == "truncate":  # a full disk, an interrupted copy
        library.write_bytes(original[: len(original) // 3])
    elif damage == "flip":
        library.write_bytes(original[:1000] + bytes([original[1000] ^ 0xFF]) + original[1001:])
    else:  # a library from before checksums, or a lost checksum file
        library.with_name(library.name + ".sha256").unlink()
    messages = []
    again = compile_library(generated, warn=messages.append)
    assert again == library and len(compiler_calls) == 2
    assert len(messages) == 1 and messages[0].startswith("warning:") and library.name in messages[0]
    assert "rebuilding" in messages[0]
    stored = library.with_name(library.name + ".sha256").read_text().strip()
    assert stored == hashlib.sha256(library.read_bytes()).hexdigest()
    compile_library(generated, warn=messages.append)
    assert len(compiler_calls) == 2 and len(messages) == 1, "an intact library was rebuilt"


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_library_that_fails_to_load_is_rebuilt(spur_pair, fresh_cache, compiler_calls):
    generated = generate_source(spur_pair.casadi)
    key = build_key(generated.files[generated.source_name], find_compiler(), COMPILE_FLAGS)
    library = fresh_cache / f"libspur_pair-{key}{codegen.LIBRARY_SUFFIX}"
    fresh_cache.mkdir()
    # right checksum, but not a library: only loading it can tell (never loaded in this process before)
    library.write_bytes(b"not a shared object\n" * 100)
    library.with_name(library.name + ".sha256").write_text(hashlib.sha256(library.read_bytes()).hexdigest())
    messages = []
    loaded = load_compiled(spur_pair.casadi, warn=messages.append)
    assert loaded.backend == "c" and loaded.library == library and len(compiler_calls) == 1
    assert len(messages) == 1 and "loading" in messages[0] and "rebuilding" in messages[0]
    x, p = np.array([0.3, -0.2]), spur_pair.casadi.parameter_vector(1.1)
    np.testing.assert_allclose(loaded.evaluate("rhs", 0.4, x, p), spur_pair.vm().evaluate("rhs", 0.4, x, p),
                               rtol=1e-13)


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_unwritable_cache_falls_back_to_a_temporary_directory(spur_pair, tmp_path, monkeypatch, compiler_calls):
    blocker = tmp_path / "a-file"
    blocker.write_text("")  # a directory below a file cannot be created, whoever runs the test (root too)
    monkeypatch.setenv("MODELGEN_CACHE_DIR", str(blocker / "cache"))
    messages = []
    library = compile_library(generate_source(spur_pair.casadi), warn=messages.append)
    assert len(messages) == 1 and messages[0].startswith("warning:") and str(blocker / "cache") in messages[0]
    assert library.exists() and blocker not in library.parents
    assert library.parent == codegen.cache_dir() and str(library.parent) in messages[0]
    compile_library(generate_source(spur_pair.casadi), warn=messages.append)
    assert len(messages) == 1 and len(compiler_calls) == 1, "the temporary cache is not reused within the run"


# --------------------------------------------------------------------------- no compiler


def _assert_vm_fallback(loaded, model):
    assert loaded.backend == "vm"
    assert loaded.library is None
    x, p = np.array([0.3, -0.2]), model.casadi.parameter_vector(1.1)
    np.testing.assert_array_equal(loaded.evaluate("rhs", 0.4, x, p),
                                  np.array(model.casadi.function("rhs")(0.4, x, p), dtype=float))


def test_no_compiler_on_path_falls_back_to_vm_with_warning(spur_pair, tmp_path, monkeypatch, fresh_cache):
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("CC", raising=False)
    assert find_compiler() is None
    messages = []
    loaded = load_compiled(spur_pair.casadi, warn=messages.append)
    _assert_vm_fallback(loaded, spur_pair)
    assert len(messages) == 1 and "no C compiler" in messages[0]
    with pytest.raises(BuildError, match="no C compiler"):
        compile_library(generate_source(spur_pair.casadi))
    assert not fresh_cache.exists() or not any(fresh_cache.iterdir())


def test_no_compiler_warning_goes_to_stderr_as_one_line(spur_pair, monkeypatch, capsys):
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    loaded = spur_pair.compiled()
    _assert_vm_fallback(loaded, spur_pair)
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning:") and "virtual machine" in lines[0]


def test_cc_environment_variable_is_preferred(monkeypatch, tmp_path):
    fake = tmp_path / "mycc"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    assert find_compiler() == str(fake)
    monkeypatch.setenv("CC", str(tmp_path / "does-not-exist"))
    assert find_compiler() != str(tmp_path / "does-not-exist")


# --------------------------------------------------------------------------- stand-alone example


def _sympy_si_rhs(model):
    evaluate = sympy_accelerations(model)
    values = [model.spec.parameter_values[s.name] for s in model.spec.parameters]
    return lambda t, x, omega: evaluate(t, x, [omega, *values])


@pytest.mark.skipif(shutil.which("make") is None or shutil.which("gcc") is None, reason="needs make and gcc")
def test_standalone_example_matches_python_rk4(seed_case_1, tmp_path):
    model = seed_case_1
    generate_source(model.casadi).write(tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ("CFLAGS", "CC")}
    build = subprocess.run(["make"], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert build.returncode == 0, build.stderr
    run = subprocess.run(["./simulate", "1000", "3"], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    header = [line for line in lines if line.startswith("#")]
    rows = [line.split() for line in lines if not line.startswith("#")]
    assert [int(r[0]) for r in rows] == [1, 2, 3]
    c_states = np.array([[float(v) for v in r[1:-1]] for r in rows])
    c_watch = np.array([float(r[-1]) for r in rows])

    # independent reference: SymPy equations, scaled by hand, RK4 in Python with the same steps
    P = model.spec.parameter_values
    omega_h = math.sqrt(P["k_mesh"] * P["r1"] ** 2 / (2 * P["J_a1"]))
    length = P["w"]
    assert f"omega_h = {omega_h:g} rad/s" in header[0] and f"L = {length:g} m" in header[0]
    n = model.casadi.n_dof
    rhs_si = _sympy_si_rhs(model)
    state_scale = np.array([length] * n + [length * omega_h] * n)
    rate_scale = np.array([length * omega_h] * n + [length * omega_h**2] * n)
    omega = 2 * math.pi * 1000.0  # rad/s, i.e. p[0] = 2 pi 1000 / omega_h in the scaled form
    p0 = omega / omega_h

    def f(tau, x_bar):
        return rhs_si(tau / omega_h, x_bar * state_scale, omega) / rate_scale

    steps, period = 200, 2 * math.pi / p0
    h = period / steps
    x, tau = np.zeros(2 * n), 0.0
    watch_index = model.reduced.state_names.index("u1")
    states, watch = [], []
    for _ in range(3):
        peak = -math.inf
        for _ in range(steps):
            k1 = f(tau, x)
            k2 = f(tau + 0.5 * h, x + 0.5 * h * k1)
            k3 = f(tau + 0.5 * h, x + 0.5 * h * k2)
            k4 = f(tau + h, x + h * k3)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            tau += h
            peak = max(peak, x[watch_index])
        states.append(x.copy())
        watch.append(peak)
    states = np.array(states)
    assert np.max(np.abs(states)) > 0.1, "the reference did not move: the comparison would be empty"
    # the C prints %.9g: agreement to one unit in the 9th significant digit (~1e-9 relative)
    assert_printed_close(c_states, states)
    assert_printed_close(c_watch, np.array(watch))


def assert_printed_close(printed, exact):
    printed, exact = np.asarray(printed, float), np.asarray(exact, float)
    magnitude = np.floor(np.log10(np.maximum(np.abs(exact), 1e-300)))
    last_digit = 10.0 ** (magnitude - 8)
    tolerance = last_digit + 1e-12 * np.max(np.abs(exact))
    error = np.abs(printed - exact)
    assert np.all(error <= tolerance), f"max error / tolerance = {np.max(error / tolerance):.3g}"


# --------------------------------------------------------------------------- committed code


@pytest.mark.parametrize("case", ["I", "II"])
def test_committed_generated_code_is_not_stale(case, seed_case_1, seed_case_2):
    model = seed_case_1 if case == "I" else seed_case_2
    # the fixtures are load_model("double-mesh-helical", {"case": case})
    assert model.name == f"double-mesh-helical-{case}"
    directory = REPO / "generated" / model.name
    command = f"modelgen codegen double-mesh-helical --set case={case}"
    if not directory.is_dir():
        pytest.fail(f"{directory} is missing: run `{command}` (from {REPO}) and commit the result")
    stale = generate_source(model.casadi).stale_files(directory)
    assert not stale, f"generated code in {directory} is stale ({', '.join(stale)}): run `{command}`"


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_compiler_identity_is_asked_once_per_compiler_file(fresh_cache, monkeypatch):
    """The first line of `cc --version`, then from the cache directory's record while the compiler's file is
    unchanged; a record of another file (a stamp that does not match) is not used."""
    compiler = find_compiler()
    real_run = subprocess.run
    asked = []

    def run(command, *args, **kwargs):
        asked.append(command)
        return real_run(command, *args, **kwargs)

    monkeypatch.setattr(subprocess, "run", run)
    expected = real_run([compiler, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    assert codegen._compiler_identity.__wrapped__(compiler) == expected and len(asked) == 1
    assert codegen._compiler_identity.__wrapped__(compiler) == expected and len(asked) == 1
    record = fresh_cache / "compilers.json"
    stamps = json.loads(record.read_text())
    record.write_text(json.dumps({stamp + "-other": "wrong" for stamp in stamps}))
    assert codegen._compiler_identity.__wrapped__(compiler) == expected and len(asked) == 2
