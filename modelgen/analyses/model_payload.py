"""A model as a task carries it to a worker that shares no files with the client.

A model reference on the client is a built-in name or the path of a topology
(``.toml``) or Python (``.py``) file, and a parameter file may go with it. A
worker on another machine has none of those paths, so the client reads them
once into a :class:`ModelPayload` (a built-in's name, or the file's name and
bytes; the parameter file's values) and the task carries that. A worker
writes the file's bytes under its own cache directory, in a folder named by
their hash and under the file's own name (so a topology file without a
``name`` gets the same model name as on the client), and loads it from there.

Topology files are identified in the derivation cache by their content
already. A Python model is identified here by the hash of its text, so that a
worker derives it once and not at every task; a ``.py`` model that imports
helper modules of its own is not self-contained and cannot run on a worker
that lacks them.

Deriving and compiling happen on first use in each worker process, under a
lock, so that two threads of one worker do not both derive; later tasks on
the worker find the equations and the compiled library in its cache.
"""

from __future__ import annotations

import hashlib
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

from ..process.errors import ModelDefinitionError
from ..params import Value, load_parameter_file

if TYPE_CHECKING:
    from ..catalog import ModelDefinition
    from ..pipeline import Model

KINDS = ("builtin", "toml", "py")
_LOCK = threading.Lock()
_DEFINITIONS: dict[tuple[str, str], "ModelDefinition"] = {}  # per process: (kind, digest) -> definition


@dataclass(frozen=True)
class ModelPayload:
    """Everything a worker needs to build a model: nothing refers to the client's files."""

    reference: str                 # as the user gave it (for messages and the provenance)
    kind: str                      # "builtin", "toml" or "py"
    filename: str = ""             # the file's own name (no directory)
    content: bytes = field(default=b"", repr=False)
    parameters: Mapping[str, Value] = field(default_factory=dict)  # the parameter file's values

    @property
    def digest(self) -> str:
        """SHA-256 of the model file's bytes that the payload carries."""
        return hashlib.sha256(self.content).hexdigest()

    def definition(self) -> "ModelDefinition":
        """The model definition, read once per process (a file is written into this process's cache first)."""
        from ..pipeline import resolve_definition

        if self.kind == "builtin":
            return resolve_definition(self.reference)
        key = (self.kind, self.digest)
        with _LOCK:
            if key not in _DEFINITIONS:
                definition = resolve_definition(str(self._materialise()))
                if self.kind == "py":
                    # the text that runs is the text hashed: the worker derives it once, not per task
                    definition = replace(definition, source=f"py:{self.digest}")
                _DEFINITIONS[key] = definition
            return _DEFINITIONS[key]

    def model(self, overrides: Mapping[str, Value] | None = None) -> "Model":
        """The model at the parameter file's values, then ``overrides``."""
        from ..pipeline import Model

        definition = self.definition()
        return Model(definition, definition.table.resolve({**self.parameters, **(overrides or {})}))

    def _materialise(self) -> Path:
        from ..process.atomic import atomic_write
        from ..numeric.codegen import cache_dir

        path = cache_dir() / "payloads" / self.digest[:24] / self.filename
        if not (path.exists() and hashlib.sha256(path.read_bytes()).hexdigest() == self.digest):
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, self.content)
        return path


def payload_for(reference: str, parameter_file: str | Path | None = None) -> ModelPayload:
    """Read a model reference and its parameter file on the client (one-line errors for missing files)."""
    parameters = dict(load_parameter_file(parameter_file)) if parameter_file is not None else {}
    for suffix, kind in ((".toml", "toml"), (".py", "py")):
        if reference.endswith(suffix):
            path = Path(reference)
            try:
                content = path.read_bytes()
            except FileNotFoundError:
                raise ModelDefinitionError(f"{path}: no such file") from None
            except OSError as exc:
                raise ModelDefinitionError(f"{path}: cannot be read ({exc.strerror or exc})") from None
            return ModelPayload(reference, kind, path.name, content, parameters)
    return ModelPayload(reference, "builtin", parameters=parameters)


@dataclass(frozen=True)
class Prepared:
    """A model ready on this worker: how long getting it ready took here and which backend it runs on."""

    model: "Model"
    seconds: float    # deriving, compiling and loading in this task (near zero once the worker has them)
    backend: str      # "compiled C" or "virtual machine"


def prepare(payload: ModelPayload, overrides: Mapping[str, Value]) -> Prepared:
    """The model of one task, derived and compiled into this worker's cache on first use (one at a time)."""
    start = time.perf_counter()
    with _LOCK_PREPARE:
        model = payload.model(overrides)
        kernel = model.kernel()
        model.static()
    backend = "compiled C" if getattr(kernel, "backend", "") == "c" else "virtual machine"
    return Prepared(model, time.perf_counter() - start, backend)


_LOCK_PREPARE = threading.Lock()
