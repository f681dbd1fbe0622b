"""How a result was made: versions, model and equations, every parameter, settings, compiler, command line.

Every result (JSON, the header of a CSV, a field of an NPZ) carries one
provenance record, so that it can be reproduced (``modelgen rerun FILE``) and two
results can be told apart. The equations are identified by the model's
derivation key (a hash of its definition, structural choices, independent
parameters and the versions of the derivation code, CasADi and SymPy) or, for a
model that has none (a Python file), by a hash of its serialised CasADi
functions.
"""

from __future__ import annotations

import datetime
import hashlib
import os
import platform
import sys
from typing import TYPE_CHECKING, Any, Sequence

from ..process.versions import installed_version

if TYPE_CHECKING:
    from ..pipeline import Model

# what differs between two runs of the same command without making their results differ
CIRCUMSTANTIAL = ("created", "cwd", "command", "library", "resumed_from", "prepared")  # prepared: a map's times


def equations_hash(model: "Model") -> tuple[str, str]:
    """(hash, what it hashes) of a model's derived equations."""
    key = model.derivation_key
    if key is not None:
        return key, "derivation key"
    digest = hashlib.sha256()
    for name, function in sorted(model.casadi.functions.items()):
        digest.update(name.encode())
        digest.update(function.serialize().encode())
    return digest.hexdigest()[:24], "sha256 of the serialised CasADi functions"


def model_record(model: "Model", reference: str | None = None) -> dict[str, Any]:
    """Name, reference, equations hash and every parameter value of one model instance."""
    key, kind = equations_hash(model)
    return {"name": model.name, "reference": reference, "equations_hash": key, "equations_hash_of": kind,
            "parameters": {p.name: model.values[p.name] for p in model.values.table}}


def backend_record(kernel=None) -> dict[str, Any]:
    """The compiler, its version and flags of a compiled kernel, or the virtual machine."""
    from ..numeric.codegen import COMPILE_FLAGS, compiler_identity, find_compiler

    from ..solvers.lapack import PARALLEL, _threads

    # large factorisations run on this many threads: their rounding moved events of the five-planet set by
    # up to 1.5e-6 of their frequency against one thread
    threads = {"factorisation_threads": _threads(), "parallel_from_unknowns": PARALLEL}
    compiler = find_compiler()
    if kernel is None or kernel.backend != "c" or compiler is None:
        return {"backend": "virtual machine", **threads}
    return {"backend": "compiled C", "compiler": compiler, "compiler_version": compiler_identity(compiler),
            "flags": list(COMPILE_FLAGS), "library": str(kernel.library), **threads}


def provenance(models: Sequence[tuple["Model", str | None]], settings: dict[str, Any], kernel=None,
               command: Sequence[str] | None = None) -> dict[str, Any]:
    """The provenance record of one result: ``models`` as (model, reference as given) pairs."""
    from .. import __version__

    return {
        "modelgen_version": __version__,
        "models": [model_record(model, reference) for model, reference in models],
        "settings": settings,
        "numerics": backend_record(kernel),
        "versions": {"python": platform.python_version(), **{p: installed_version(p) for p in ("casadi", "numpy", "sympy")}},
        "platform": f"{platform.system()} {platform.machine()}",
        "command": ["modelgen", *command] if command is not None else list(sys.argv),
        "cwd": os.getcwd(),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def differences(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """What differs between two provenance records, circumstances (time, directory, command) left out."""
    lines = []
    for key in sorted(set(old) | set(new)):
        if key in CIRCUMSTANTIAL:
            continue
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            lines += differences(a, b, f"{prefix}{key}.")
        elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b) and all(
                isinstance(x, dict) and isinstance(y, dict) for x, y in zip(a, b)):
            for i, (x, y) in enumerate(zip(a, b)):
                lines += differences(x, y, f"{prefix}{key}[{i}].")
        elif a != b:
            lines.append(f"{prefix}{key}: {a!r} -> {b!r}")
    return lines
