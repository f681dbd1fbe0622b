"""Generate C for a CasADi model, compile it, cache it and load it back.

One translation unit per model instance holds every function (both forms).
Generation is deterministic: the same model gives the same bytes. Compiled
libraries are cached by a hash of the C source, the CasADi version, the
compiler and its flags, and are written under a temporary name and moved into
place with ``os.replace``, so concurrent processes never load a partial file.

The cache defends itself: every library has a SHA-256 checksum beside it,
checked before the library is loaded (loading a truncated library can end
the process with a bus error), and a library that is damaged, has no checksum
or fails to load is rebuilt once, with a warning. Builds of one library take a
lock, so two processes that need it at once compile it once. A cache directory
that cannot be written is replaced by a temporary one for the run, with a
warning.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import os
import platform
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Callable, Iterator, Mapping, Sequence, TypeVar

import numpy as np

from ..process.atomic import atomic_write
from ..process.errors import BuildError
from ..process.versions import installed_version
from .casadi_model import CasadiModel, all_function_names

if TYPE_CHECKING:  # CasADi generates and loads code; finding a library compiled before needs none of it
    import casadi as ca

COMPILE_FLAGS = ("-O3", "-march=native", "-fPIC", "-shared")
TEMPLATE_DIR = Path(__file__).with_name("templates")


@dataclass(frozen=True)
class GeneratedSource:
    """The C files of one model, as bytes by file name."""

    model: CasadiModel
    files: Mapping[str, bytes] = field(repr=False)

    @property
    def source_name(self) -> str:
        """File name of the generated C source (``<c_name>.c``)."""
        return f"{self.model.c_name}.c"

    def write(self, directory: str | Path) -> list[Path]:
        """Write every file into ``directory`` (created if missing), atomically; returns their paths."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        written = []
        for name, content in self.files.items():
            target = directory / name
            atomic_write(target, content)
            written.append(target)
        return written

    def stale_files(self, directory: str | Path) -> list[str]:
        """Files in ``directory`` that are missing or differ from this generation."""
        directory = Path(directory)
        stale = []
        for name, content in self.files.items():
            target = directory / name
            if not target.exists() or target.read_bytes() != content:
                stale.append(name)
        return stale


def generate_source(model: CasadiModel) -> GeneratedSource:
    """C source and header of every model function, plus the stand-alone example.

    Kept with the model object: ``report`` lists the files and then loads the library, whose build key is the
    source's hash, and CasADi's code generation is a tenth of a second for the seed model.
    """
    generated = model.__dict__.get("_generated_source")
    if generated is None:
        files = generate_c(model.c_name, [model.functions[name] for name in all_function_names(model)])
        files["model_info.h"] = _model_info_header(model).encode()
        files["main.c"] = _render("main.c", model).encode()
        files["Makefile"] = _render("Makefile", model).encode()
        generated = model.__dict__["_generated_source"] = GeneratedSource(model, MappingProxyType(files))
    return generated


def generate_c(c_name: str, functions: list[ca.Function]) -> dict[str, bytes]:
    """One C translation unit (``<c_name>.c`` and its header) holding ``functions``."""
    import tempfile

    import casadi as ca

    with tempfile.TemporaryDirectory() as tmp:
        generator = ca.CodeGenerator(f"{c_name}.c", {"with_header": True})
        for function in functions:
            generator.add(function)
        generator.generate(tmp + os.sep)
        return {
            f"{c_name}.c": Path(tmp, f"{c_name}.c").read_bytes(),
            f"{c_name}.h": Path(tmp, f"{c_name}.h").read_bytes(),
        }


def _render(template: str, model: CasadiModel) -> str:
    text = (TEMPLATE_DIR / template).read_text()
    first_mesh = next((o.name for o in model.outputs if o.kind == "mesh"), model.outputs[0].name)
    replacements = {
        "@PREFIX@": model.c_name,
        "@MODEL@": model.name,
        "@WATCH_INDEX@": str(model.output_index(first_mesh)),
        "@WATCH_NAME@": first_mesh,
    }
    for key, value in replacements.items():
        text = text.replace(key, value)
    return text


def _c_string_list(items) -> str:
    return ", ".join(f'"{item}"' for item in items)


def _model_info_header(model: CasadiModel) -> str:
    guard = f"{model.c_name.upper()}_MODEL_INFO_H"
    defaults = ", ".join(repr(float(v)) for v in model.parameter_defaults)
    lines = [
        f"/* Model '{model.name}': argument layout of the generated functions (written by modelgen). */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "/* Every function takes (t, x, p): t time, x the state, p the parameters.",
        " * Scaled form (no suffix): tau = omega_h t, x / L, p[0] = Omega / omega_h.",
        " * SI form (suffix _si): t in s, SI state, p[0] = Omega in rad/s.",
        " * <prefix>_scales(p) returns [omega_h, L]. */",
        f"#define MODEL_N_STATES {model.n_states}",
        f"#define MODEL_N_PARAMS {len(model.parameter_names)}",
        f"#define MODEL_N_OUTPUTS {len(model.outputs)}",
        f"static const char *model_state_names[] = {{{_c_string_list(model.state_names)}}};",
        f"static const char *model_parameter_names[] = {{{_c_string_list(model.parameter_names)}}};",
        f"static const char *model_output_names[] = {{{_c_string_list(o.name for o in model.outputs)}}};",
        f"static const double model_parameter_defaults[] = {{{defaults}}};",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)


# --------------------------------------------------------------------------- compiling


def find_compiler() -> str | None:
    """The system C compiler: $CC, then cc, gcc, clang."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


Warn = Callable[[str], None]


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def configured_cache_dir() -> Path:
    """$MODELGEN_CACHE_DIR, else $XDG_CACHE_HOME/modelgen or ~/.cache/modelgen."""
    root = os.environ.get("MODELGEN_CACHE_DIR")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "modelgen"


_USABLE: dict[str, Path] = {}


def cache_dir(warn: Warn | None = None) -> Path:
    """The cache directory, created if needed; a temporary one (with a warning, once) if it cannot be written."""
    configured = configured_cache_dir()
    key = str(configured)
    if key not in _USABLE:
        try:
            configured.mkdir(parents=True, exist_ok=True)
            probe = configured / f".probe-{os.getpid()}-{id(_USABLE)}"
            os.close(os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            os.unlink(probe)
            _USABLE[key] = configured
        except OSError as exc:
            import tempfile

            fallback = Path(tempfile.mkdtemp(prefix="modelgen-cache-"))
            atexit.register(shutil.rmtree, fallback, True)
            (warn or _stderr)(f"warning: the cache directory {configured} cannot be written "
                              f"({exc.strerror or exc}); using {fallback} for this run "
                              "(set MODELGEN_CACHE_DIR to a writable directory to keep compiled models)")
            _USABLE[key] = fallback
    return _USABLE[key]


def compiler_identity(compiler: str) -> str:
    """The first line of ``compiler --version`` (or its path): what the cache keys and provenance record."""
    return _compiler_identity(compiler)


@functools.lru_cache(maxsize=8)
def _compiler_identity(compiler: str) -> str:
    """From the cache directory while the compiler's file is unchanged (a warm run would otherwise start the
    compiler once just to ask it)."""
    import json

    try:
        info = os.stat(compiler)
        stamp = f"{os.path.realpath(compiler)}:{info.st_size}:{info.st_mtime_ns}"
    except OSError:
        stamp = None
    record = cache_dir() / "compilers.json"
    try:
        known = json.loads(record.read_text())
    except (OSError, ValueError):
        known = {}
    if not isinstance(known, dict):
        known = {}
    if stamp is not None and isinstance(known.get(stamp), str):
        return known[stamp]
    import subprocess

    try:
        version = subprocess.run([compiler, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        version = ""
    identity = version.splitlines()[0] if version else compiler
    if stamp is not None:
        try:
            atomic_write(record, json.dumps({**known, stamp: identity}, sort_keys=True).encode())
        except OSError:
            pass
    return identity


def _cpu_identity() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def build_key(source: "bytes | Sequence[bytes]", compiler: str, flags: tuple[str, ...]) -> str:
    """Cache key of a compiled library: a hash of its C sources, the CasADi version, the compiler's identity and flags,
    the machine and its CPU.
    """
    digest = hashlib.sha256()
    units = (source,) if isinstance(source, bytes) else tuple(source)
    for part in (*units, installed_version("casadi").encode(), _compiler_identity(compiler).encode(),
                 " ".join(flags).encode(), platform.machine().encode(), _cpu_identity().encode()):
        digest.update(part)
        digest.update(b"\0")
    return digest.hexdigest()[:20]


def compile_library(generated: GeneratedSource, flags: tuple[str, ...] = COMPILE_FLAGS,
                    compiler: str | None = None, warn: Warn | None = None) -> Path:
    """Compile (or reuse from the cache) the shared library of a generated model."""
    return compile_source(generated.model.c_name, generated.files[generated.source_name], flags, compiler,
                          warn=warn)


LIBRARY_SUFFIX = ".dylib" if sys.platform == "darwin" else ".so"


def _alias_path(c_name: str, alias: str, compiler: str, flags: tuple[str, ...]) -> Path:
    return cache_dir() / f"lib{c_name}-{build_key(alias.encode(), compiler, flags)}-id{LIBRARY_SUFFIX}"


def cached_library(c_name: str, alias: str, flags: tuple[str, ...] = COMPILE_FLAGS) -> Path | None:
    """A library compiled before under ``alias`` (a key that determines its source), if it is there and intact."""
    compiler = find_compiler()
    if compiler is None:
        return None
    path = _alias_path(c_name, alias, compiler, flags)
    return path if _problem(path) is None else None


def compile_source(c_name: str, source: "bytes | Sequence[bytes]", flags: tuple[str, ...] = COMPILE_FLAGS,
                   compiler: str | None = None, alias: str | None = None, warn: Warn | None = None) -> Path:
    """Compile C translation units (one, or several that are compiled in parallel and linked) into a cached
    shared library and return its path.

    With ``alias`` the library is filed under that key instead (see :func:`cached_library`). A cached library
    that is damaged or has no checksum is rebuilt, with a warning.
    """
    compiler = compiler or find_compiler()
    if compiler is None:
        raise BuildError("no C compiler found (set CC or install gcc)")
    key = build_key(source, compiler, flags)
    directory = cache_dir(warn)
    library = directory / f"lib{c_name}-{key}{LIBRARY_SUFFIX}"
    if alias is not None:
        library = _alias_path(c_name, alias, compiler, flags)
    if _problem(library) is None:
        return library
    with _locked(library):
        problem = _problem(library)  # another process may have built it while this one waited
        if problem is None:
            return library
        if problem != "missing":
            (warn or _stderr)(f"warning: the cached library {library.name} {problem}; rebuilding it")
        _compile(c_name, source, compiler, flags, directory, library)
    return library


def _checksum_path(library: Path) -> Path:
    return library.with_name(library.name + ".sha256")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _problem(library: Path) -> str | None:
    """None if the library is there and matches its checksum, else what is wrong with it."""
    if not library.exists():
        return "missing"
    try:
        stored = _checksum_path(library).read_text().strip()
    except OSError:
        return "has no checksum"
    try:
        actual = _digest(library)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    return None if actual == stored else "does not match its checksum (truncated or damaged)"


@contextlib.contextmanager
def _locked(library: Path) -> Iterator[None]:
    """An exclusive lock on one library's build, held by one process at a time (where fcntl exists)."""
    try:
        import fcntl
    except ImportError:  # no advisory locks: the atomic writes still keep every file whole
        yield
        return
    with open(library.with_name(f".{library.name}.lock"), "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def discard(library: Path) -> None:
    """Remove a cached library and its checksum (one that failed to load)."""
    with _locked(library):
        for path in (library, _checksum_path(library)):
            with contextlib.suppress(FileNotFoundError):
                path.unlink()


# bytes of C beyond which a unit is compiled at -O1: -O3 of a five-planet set's kernel (1.2 MB) takes about
# 1.6 times as long as -O1 and makes a period of the variational equations 2.5 times faster
# (benchmarks/bench_compile.py); CasADi functions of tens of thousands of instructions each take minutes at -O3
LARGE_UNIT = 4_000_000


def unit_flags(flags: tuple[str, ...], size: int) -> tuple[str, ...]:
    """Flags of one translation unit: -O3 becomes -O1 for a unit larger than LARGE_UNIT."""
    return tuple("-O1" if f == "-O3" and size > LARGE_UNIT else f for f in flags)


def _compile(c_name: str, source: "bytes | Sequence[bytes]", compiler: str, flags: tuple[str, ...],
             directory: Path, library: Path):
    """Compile into a temporary file, then move it and its checksum into place (each atomic)."""
    import tempfile

    units = (source,) if isinstance(source, bytes) else tuple(source)
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        out = Path(tmp) / library.name
        names = [f"{c_name}.c"] + [f"{c_name}_{i}.c" for i in range(1, len(units))]
        for name, unit in zip(names, units):
            Path(tmp, name).write_bytes(unit)
        # sources are named relative to the build directory, so the library does not record a random path
        if len(units) == 1:
            _run_compiler(c_name, compiler, [*unit_flags(flags, len(units[0])), names[0], "-o", out.name, "-lm"],
                          tmp, out)
        else:
            objects = [name[:-2] + ".o" for name in names]
            compile_flags = tuple(f for f in flags if f != "-shared")
            import concurrent.futures  # here: its import (threading, logging) costs every warm start 10 ms

            with concurrent.futures.ThreadPoolExecutor(min(len(units), os.cpu_count() or 1)) as pool:
                jobs = [pool.submit(_run_compiler, name[:-2], compiler,
                                    [*unit_flags(compile_flags, len(unit)), "-c", name, "-o", obj], tmp,
                                    Path(tmp, obj))
                        for name, unit, obj in zip(names, units, objects)]
                for job in jobs:
                    job.result()
            _run_compiler(c_name, compiler, [*flags, *objects, "-o", out.name, "-lm"], tmp, out)
        atomic_write(_checksum_path(library), _digest(out).encode() + b"\n")
        os.replace(out, library)


def run_compiler(compiler: str, arguments: list[str], cwd: str, failure: str, runner: str) -> None:
    """Run ``compiler`` with ``arguments`` in ``cwd``; a failure is a one-line :class:`BuildError` that starts
    with ``failure`` and names what ran (``runner``) and the compiler's first line of complaint."""
    import subprocess

    try:
        result = subprocess.run([compiler, *arguments], capture_output=True, text=True, cwd=cwd)
    except OSError as exc:
        raise BuildError(f"{failure}: cannot run the compiler {compiler}: {exc.strerror or exc}") from None
    if result.returncode != 0:
        lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
        said = f": {lines[0].strip()}" if lines else " and printed nothing"
        raise BuildError(f"{failure}: {runner} exited with status {result.returncode}{said}")


def _run_compiler(c_name: str, compiler: str, arguments: list[str], cwd: str, out: Path) -> None:
    run_compiler(compiler, arguments, cwd, f"compiling {c_name}.c failed", f"the compiler {compiler}")
    if not out.exists():
        raise BuildError(f"compiling {c_name}.c failed: the compiler {compiler} exited with status 0 "
                         "but wrote no library")


Loaded = TypeVar("Loaded")


def load_or_rebuild(library: Path, load: Callable[[Path], Loaded], rebuild: Callable[[], Path],
                    warn: Warn | None = None) -> Loaded:
    """Load a cached library; if that fails, discard it, rebuild it once (with a warning) and load that."""
    try:
        return load(library)
    except BuildError as exc:
        (warn or _stderr)(f"warning: {exc}; rebuilding {library.name}")
    discard(library)
    return load(rebuild())


@dataclass(frozen=True)
class LoadedModel:
    """Model functions ready to evaluate, from compiled C or the CasADi virtual machine."""

    model: CasadiModel
    backend: str
    library: Path | None
    functions: Mapping[str, ca.Function] = field(repr=False)

    def function(self, role: str, form: str = "scaled") -> ca.Function:
        """The loaded function of ``role`` in the ``scaled`` or ``si`` form."""
        return self.functions[self.model.function_name(role, form)]

    def evaluate(self, role: str, t: float, x, p, form: str = "scaled") -> np.ndarray:
        """Evaluate the function of ``role`` at time ``t``, state ``x`` and parameters ``p`` as a float array."""
        return np.array(self.function(role, form)(t, x, p), dtype=float)

    def scales(self, p) -> tuple[float, float]:
        """(omega_h, L): the time and length scales at the parameter vector ``p``."""
        omega_h, length = np.array(self.functions[f"{self.model.c_name}_scales"](p), dtype=float).ravel()
        return float(omega_h), float(length)


def virtual_machine(model: CasadiModel) -> LoadedModel:
    """The SX functions themselves, evaluated by CasADi's virtual machine."""
    return LoadedModel(model, "vm", None, model.functions)


NO_COMPILER = "warning: no C compiler found; using the CasADi virtual machine (slower)"


def compiler_or_warn(warn=None) -> bool:
    """True if a C compiler exists; otherwise say once per call site that the VM is used instead."""
    if find_compiler() is not None:
        return True
    (warn or (lambda m: print(m, file=sys.stderr)))(NO_COMPILER)
    return False


def load_compiled(model: CasadiModel, flags: tuple[str, ...] = COMPILE_FLAGS, warn=None) -> LoadedModel:
    """Compiled functions, or the virtual machine with a warning when no compiler exists."""
    if not compiler_or_warn(warn):
        return virtual_machine(model)
    generated = generate_source(model)
    names = all_function_names(model)

    def load(library: Path) -> LoadedModel:
        return LoadedModel(model, "c", library, load_functions(names, library))

    return load_or_rebuild(compile_library(generated, flags, warn=warn), load,
                           lambda: compile_library(generated, flags, warn=warn), warn)


def load_functions(names, library: Path) -> dict[str, ca.Function]:
    """Functions of a compiled library, by name."""
    import casadi as ca

    try:
        return {name: ca.external(name, str(library)) for name in names}
    except RuntimeError as exc:
        raise BuildError(f"loading {library.name} failed: {str(exc).splitlines()[0]}") from None
