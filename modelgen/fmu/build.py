"""Compile an FMU's shared library and write the ``.fmu`` archive (a zip file) atomically.

The output path is checked before anything is generated (it must end in ``.fmu`` and its directory must be
writable); the archive is written to a temporary file beside it and moved into place only when complete, so
a failure (a compiler error, an interruption) leaves no FMU, and an existing one untouched.
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..process.atomic import atomic_file
from ..process.errors import BuildError, ModelgenError
from ..numeric.codegen import find_compiler, run_compiler, unit_flags
from .description import guid, model_description
from .sources import FmuSources, generate_sources, with_guid
from .variables import DEFAULT_STEPS_PER_PERIOD, FmuLayout, build_layout

# portable code (no -march=native): the FMU is meant to run on other machines of the platform
COMPILE_FLAGS = ("-O3", "-fPIC", "-fvisibility=hidden")


@dataclass(frozen=True)
class FmuExport:
    """A written FMU: where, its layout, the time of each stage in seconds, the archive's size in bytes."""

    path: Path
    layout: FmuLayout
    platform: str
    seconds: dict[str, float]
    size: int


def platform_folder() -> str:
    """The FMI 2.0 folder name of this platform's binaries."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = platform.system()
    if system == "Linux":
        return f"linux{bits}"
    if system == "Darwin":
        return f"darwin{bits}"
    if system == "Windows":
        return f"win{bits}"
    raise BuildError(f"FMI 2.0 has no binaries folder for the platform {system}")


def _library_suffix() -> str:
    return {"Darwin": ".dylib", "Windows": ".dll"}.get(platform.system(), ".so")


def check_output(path: str | Path) -> Path:
    """The output path, checked: a ``.fmu`` file in a writable directory (one-line error otherwise)."""
    path = Path(path)
    if path.suffix != ".fmu":
        raise ModelgenError(f"--fmu must name a .fmu file, got '{path}'")
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise ModelgenError(f"cannot write {path}: the directory {directory} does not exist")
    if path.is_dir():
        raise ModelgenError(f"cannot write {path}: it is a directory")
    try:  # a probe, not os.access: root passes that test where the file system still refuses
        fd, probe = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ModelgenError(f"cannot write {path}: the directory {directory} is not writable "
                            f"({exc.strerror or exc})") from None
    return path


def _run(compiler: str, arguments: list[str], cwd: str, what: str) -> None:
    run_compiler(compiler, arguments, cwd, "building the FMU failed", f"compiling {what} with {compiler}")


def compile_library(sources: FmuSources, identifier: str, directory: Path, compiler: str | None = None) -> Path:
    """Compile the units of ``sources`` (in parallel) and link the FMU's shared library in ``directory``."""
    compiler = compiler or find_compiler()
    if compiler is None:
        raise BuildError("building the FMU needs a C compiler (set CC or install gcc)")
    for name, content in sources.files.items():
        (directory / name).write_bytes(content)
    objects = [name[:-2] + ".o" for name in sources.units]
    import concurrent.futures

    def unit(name: str, obj: str) -> None:
        flags = unit_flags(COMPILE_FLAGS, len(sources.files[name]))
        _run(compiler, [*flags, "-c", name, "-o", obj], str(directory), name)

    with concurrent.futures.ThreadPoolExecutor(min(len(objects), os.cpu_count() or 1)) as pool:
        for job in [pool.submit(unit, name, obj) for name, obj in zip(sources.units, objects)]:
            job.result()
    library = directory / f"{identifier}{_library_suffix()}"
    _run(compiler, ["-shared", "-fPIC", *objects, "-o", library.name, "-lm"], str(directory), "the library")
    if not library.exists():
        raise BuildError(f"building the FMU failed: the compiler {compiler} wrote no library")
    return library


def export_fmu(model, path: str | Path, f_mesh_hz: float | None = None,
               steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
               progress: Callable[[str], None] | None = None) -> FmuExport:
    """Write an FMI 2.0 FMU (Model Exchange and Co-Simulation) of ``model`` (a :class:`~modelgen.pipeline.Model`).

    Parameters
    ----------
    model
        The model instance (its parameter values are the FMU's start values).
    path
        The ``.fmu`` file to write.
    f_mesh_hz
        Start value of the mesh-frequency parameter (default Omega = omega_h).
    steps_per_period
        Start value of the Co-Simulation inner step (RK4 steps per excitation period).
    progress
        Called with a line per stage.
    """
    say = progress or (lambda message: None)
    path = check_output(path)
    seconds: dict[str, float] = {}
    start = time.perf_counter()
    say("deriving the model and laying out the FMU's variables")
    layout = build_layout(model, f_mesh_hz, steps_per_period)
    seconds["derive"] = time.perf_counter() - start
    mark = time.perf_counter()
    say("generating C (kernel, static equilibrium, FMI 2.0 interface)")
    draft = generate_sources(model, layout)
    guid_text = guid(layout, [draft.files[name] for name in sorted(draft.files)])
    sources = with_guid(draft, guid_text)
    from .. import __version__

    xml = model_description(layout, guid_text, sorted(sources.files), __version__,
                            f"{model.definition.summary} (generated by modelgen)")
    seconds["generate"] = time.perf_counter() - mark
    mark = time.perf_counter()
    folder = platform_folder()
    say(f"compiling the shared library for {folder}")
    with tempfile.TemporaryDirectory(prefix="modelgen-fmu-") as tmp:
        library = compile_library(sources, layout.identifier, Path(tmp))
        seconds["compile"] = time.perf_counter() - mark
        mark = time.perf_counter()
        try:
            _write_archive(path, xml, library, folder, layout, sources)
        except OSError as exc:
            raise ModelgenError(f"cannot write {path}: {exc.strerror or exc}") from None
    seconds["zip"] = time.perf_counter() - mark
    seconds["total"] = time.perf_counter() - start
    return FmuExport(path, layout, folder, seconds, path.stat().st_size)


def _write_archive(path: Path, xml: bytes, library: Path, folder: str, layout: FmuLayout,
                   sources: FmuSources) -> None:
    """The zip file, written beside ``path`` and moved over it when complete."""
    with atomic_file(path) as handle:
        with zipfile.ZipFile(handle, "w", zipfile.ZIP_DEFLATED) as archive:
            _add(archive, "modelDescription.xml", xml)
            _add(archive, f"binaries/{folder}/{library.name}", library.read_bytes(), 0o755)
            for name in sorted(sources.files):
                _add(archive, f"sources/{name}", sources.files[name])
            _add(archive, "sources/README.txt", _sources_readme(layout.identifier, sources).encode())


def _add(archive: zipfile.ZipFile, name: str, content: bytes, mode: int = 0o644) -> None:
    """A member with ordinary permissions and a fixed date (the same FMU gives the same archive)."""
    info = zipfile.ZipInfo(name, date_time=(2000, 1, 1, 0, 0, 0))
    info.external_attr = (0o100000 | mode) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    archive.writestr(info, content)


def _sources_readme(identifier: str, sources: FmuSources) -> str:
    return (f"C sources of this FMU (written by modelgen). To build the binary for another platform:\n"
            f"  cc -O2 -fPIC -fvisibility=hidden -shared -o {identifier}.so {' '.join(sources.units)} -lm\n"
            "(or `make`), and put it in ../binaries/<platform>/. The fmi2*.h headers are the FMI 2.0 standard's\n"
            "own (2-Clause BSD License, text in each file).\n")
