"""Generate C for a CasADi model, compile it, cache it and load it back.

One translation unit per model instance holds every function (both forms).
Generation is deterministic: the same model gives the same bytes. Compiled
libraries are cached by a hash of the C source, the CasADi version, the
compiler and its flags, and are written under a temporary name and moved into
place with ``os.replace``, so concurrent processes never load a partial file.
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import casadi as ca
import numpy as np

from ..errors import BuildError
from .casadi_model import CasadiModel, all_function_names

COMPILE_FLAGS = ("-O3", "-march=native", "-fPIC", "-shared")
TEMPLATE_DIR = Path(__file__).with_name("templates")


@dataclass(frozen=True)
class GeneratedSource:
    """The C files of one model, as bytes by file name."""

    model: CasadiModel
    files: Mapping[str, bytes] = field(repr=False)

    @property
    def source_name(self) -> str:
        return f"{self.model.c_name}.c"

    def write(self, directory: str | Path) -> list[Path]:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        written = []
        for name, content in self.files.items():
            target = directory / name
            _atomic_write(target, content)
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
    """C source and header of every model function, plus the stand-alone example."""
    files = generate_c(model.c_name, [model.functions[name] for name in all_function_names(model)])
    files["model_info.h"] = _model_info_header(model).encode()
    files["main.c"] = _render("main.c", model).encode()
    files["Makefile"] = _render("Makefile", model).encode()
    return GeneratedSource(model, files)


def generate_c(c_name: str, functions: list[ca.Function]) -> dict[str, bytes]:
    """One C translation unit (``<c_name>.c`` and its header) holding ``functions``."""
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


def _atomic_write(target: Path, content: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(content)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file ordinary permissions
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# --------------------------------------------------------------------------- compiling


def find_compiler() -> str | None:
    """The system C compiler: $CC, then cc, gcc, clang."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


def cache_dir() -> Path:
    root = os.environ.get("MODELGEN_CACHE_DIR")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "modelgen"


@functools.lru_cache(maxsize=8)
def _compiler_identity(compiler: str) -> str:
    try:
        version = subprocess.run([compiler, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        version = ""
    return version.splitlines()[0] if version else compiler


def _cpu_identity() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def build_key(source: bytes, compiler: str, flags: tuple[str, ...]) -> str:
    digest = hashlib.sha256()
    for part in (source, ca.__version__.encode(), _compiler_identity(compiler).encode(),
                 " ".join(flags).encode(), platform.machine().encode(), _cpu_identity().encode()):
        digest.update(part)
        digest.update(b"\0")
    return digest.hexdigest()[:20]


def compile_library(generated: GeneratedSource, flags: tuple[str, ...] = COMPILE_FLAGS,
                    compiler: str | None = None) -> Path:
    """Compile (or reuse from the cache) the shared library of a generated model."""
    return compile_source(generated.model.c_name, generated.files[generated.source_name], flags, compiler)


LIBRARY_SUFFIX = ".dylib" if sys.platform == "darwin" else ".so"


def _alias_path(c_name: str, alias: str, compiler: str, flags: tuple[str, ...]) -> Path:
    return cache_dir() / f"lib{c_name}-{build_key(alias.encode(), compiler, flags)}-id{LIBRARY_SUFFIX}"


def cached_library(c_name: str, alias: str, flags: tuple[str, ...] = COMPILE_FLAGS) -> Path | None:
    """A library compiled before under ``alias`` (a key that determines its source), if there is one."""
    compiler = find_compiler()
    if compiler is None:
        return None
    path = _alias_path(c_name, alias, compiler, flags)
    return path if path.exists() else None


def compile_source(c_name: str, source: bytes, flags: tuple[str, ...] = COMPILE_FLAGS,
                   compiler: str | None = None, alias: str | None = None) -> Path:
    """Compile one C translation unit into a cached shared library and return its path.

    With ``alias`` the library is filed under that key instead (see :func:`cached_library`).
    """
    compiler = compiler or find_compiler()
    if compiler is None:
        raise BuildError("no C compiler found (set CC or install gcc)")
    key = build_key(source, compiler, flags)
    directory = cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    library = directory / f"lib{c_name}-{key}{LIBRARY_SUFFIX}"
    if alias is not None:
        library = _alias_path(c_name, alias, compiler, flags)
    if library.exists():
        return library
    _compile(c_name, source, compiler, flags, directory, library)
    return library


def _compile(c_name: str, source: bytes, compiler: str, flags: tuple[str, ...], directory: Path, library: Path):
    """Compile into a temporary file, then move it into place (atomic)."""
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        src = Path(tmp) / f"{c_name}.c"
        src.write_bytes(source)
        out = Path(tmp) / library.name
        command = [compiler, *flags, str(src), "-o", str(out), "-lm"]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            first = (result.stderr.strip().splitlines() or ["(no message)"])[0]
            raise BuildError(f"compiling {c_name}.c failed: {first}")
        os.replace(out, library)


@dataclass(frozen=True)
class LoadedModel:
    """Model functions ready to evaluate, from compiled C or the CasADi virtual machine."""

    model: CasadiModel
    backend: str
    library: Path | None
    functions: Mapping[str, ca.Function] = field(repr=False)

    def function(self, role: str, form: str = "scaled") -> ca.Function:
        return self.functions[self.model.function_name(role, form)]

    def evaluate(self, role: str, t: float, x, p, form: str = "scaled") -> np.ndarray:
        return np.array(self.function(role, form)(t, x, p), dtype=float)

    def scales(self, p) -> tuple[float, float]:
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
    library = compile_library(generated, flags)
    return LoadedModel(model, "c", library, load_functions(all_function_names(model), library))


def load_functions(names, library: Path) -> dict[str, ca.Function]:
    """Functions of a compiled library, by name."""
    try:
        return {name: ca.external(name, str(library)) for name in names}
    except RuntimeError as exc:
        raise BuildError(f"loading {library.name} failed: {str(exc).splitlines()[0]}") from None
