"""Derived numeric models on disk, so that a warm start needs no SymPy.

Deriving a gear train (Lagrange, reduction, conversion to CasADi) takes
seconds and is deterministic: the same definition, the same structural choices
(``case``, stiffness model, ...) and the same set of independent parameter
symbols give the same CasADi functions, whatever the parameter values, which
are inputs of those functions. So the functions are stored once, serialised by
CasADi, under a key made of all of that plus the versions of modelgen's
derivation code, CasADi and SymPy; parameter values are filled in at load time.
Files are written atomically and carry a SHA-256 checksum of their content: a
damaged serialised function can deserialise into a different function or crash
the process, so a file that cannot be read or does not match its checksum is
ignored with a warning (and rewritten), never trusted.
"""

from __future__ import annotations

import functools
import hashlib
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterator, Mapping

from .casadi_model import CasadiModel, OutputInfo
from ..process.atomic import atomic_write
from ..process.versions import installed_version
from .codegen import cache_dir

if TYPE_CHECKING:
    from ..catalog import ModelDefinition
    from ..params import ParameterValues

FORMAT = 2
PACKAGE = Path(__file__).resolve().parent.parent
CODE = ("catalog.py", "params.py", "symbolic", "numeric", "equilibrium.py")
VALUES_KEPT = 64  # parameter sets whose small results (scales, rest state) a model keeps


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Hash of the modelgen sources that decide what a derivation produces."""
    digest = hashlib.sha256()
    for entry in CODE:
        path = PACKAGE / entry
        files = sorted(path.rglob("*")) if path.is_dir() else [path]
        for file in files:
            if file.is_file() and file.suffix in (".py", ".c", ".h") and "__pycache__" not in file.parts:
                digest.update(str(file.relative_to(PACKAGE)).encode())
                digest.update(file.read_bytes())
    return digest.hexdigest()


def derivation_key(definition: "ModelDefinition", values: "ParameterValues") -> str | None:
    """Key of a model's derived equations, or None if its definition cannot be identified (a .py model)."""
    identity = definition.cache_identity
    if identity is None:
        return None
    structural = {p.name: values[p.name] for p in values.table if p.structural}
    symbols: list[str] = []
    for p in values.table:
        if p.kind == "real":
            name = values.symbol_name(p.name)
            if name not in symbols:
                symbols.append(name)
    payload = json.dumps([FORMAT, code_fingerprint(), installed_version("casadi"), installed_version("sympy"),
                          identity, structural,
                          symbols, value_pattern(values, symbols)], sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()[:24]


def value_pattern(values: "ParameterValues", symbols: list[str]) -> tuple[list[str], list[list[str]]]:
    """The parameters that are zero, and the groups of parameters with equal values.

    The reduction's rank analysis runs at the model's values, and these are the coincidences that change
    it: a zero stiffness removes a spring, equal angles or radii can make one relative coordinate depend
    on others. Models that differ in them are derived separately; any other change of value reuses the
    derivation (the equations are symbolic in every parameter).
    """
    groups: dict[float, list[str]] = {}
    for name in symbols:
        groups.setdefault(float(values[name]), []).append(name)
    zeros = sorted(groups.get(0.0, []))
    equal = sorted(sorted(names) for value, names in groups.items() if len(names) > 1 and value != 0.0)
    return zeros, equal


def _path(key: str, stage: str) -> Path:
    return cache_dir() / "models" / f"{key}-{stage}.json"


def _checksum(data: dict) -> str:
    body = {k: v for k, v in data.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def store(key: str, stage: str, data: dict) -> None:
    """Write one stage with its checksum (best effort: a cache that cannot be written is skipped)."""
    path = _path(key, stage)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, json.dumps({**data, "sha256": _checksum(data)}).encode())
    except OSError:
        pass


def load(key: str, stage: str) -> dict | None:
    """One stored stage, or None if there is none or it is damaged (then with a warning)."""
    path = _path(key, stage)
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        return _damaged(path, f"cannot be read ({exc})")
    try:
        data = json.loads(text)
    except ValueError:
        return _damaged(path, "is not valid JSON (truncated or damaged)")
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        return None  # written by another version of modelgen: replaced without comment
    if data.get("sha256") != _checksum(data):
        return _damaged(path, "does not match its checksum (damaged)")
    return data


def load_value(key: str, parameters: str, name: str):
    """A small result of the model ``key`` at the parameter set with hash ``parameters`` (None if not stored)."""
    data = load(key, "values")
    entry = data.get("entries", {}).get(parameters) if data is not None else None
    return entry.get(name) if isinstance(entry, dict) else None


def store_value(key: str, parameters: str, name: str, value) -> None:
    """Keep a small result (JSON) of the model at one parameter set; the oldest sets are dropped beyond
    VALUES_KEPT, so that a parameter study does not grow the cache without bound."""
    data = load(key, "values")
    entries = dict(data["entries"]) if data is not None and isinstance(data.get("entries"), dict) else {}
    entry = entries.pop(parameters, {})
    entry = {**(entry if isinstance(entry, dict) else {}), name: value}
    entries[parameters] = entry
    while len(entries) > VALUES_KEPT:
        entries.pop(next(iter(entries)))
    store(key, "values", {"format": FORMAT, "entries": entries})


def _damaged(path: Path, problem: str) -> None:
    print(f"warning: the cached model {path.name} {problem}; deriving it again", file=sys.stderr)
    return None


def casadi_to_data(model: CasadiModel) -> dict:
    """A CasADi model as JSON-ready data: names, units, outputs, switches and its serialised functions."""
    return {
        "format": FORMAT, "name": model.name, "c_name": model.c_name, "state_names": list(model.state_names),
        "state_units": list(model.state_units), "parameter_names": list(model.parameter_names),
        "outputs": [[o.name, o.kind, o.unit, o.description] for o in model.outputs],
        "has_scaling": model.has_scaling, "switch_names": list(model.switch_names),
        "discontinuous": model.discontinuous,
        "functions": {name: f.serialize() for name, f in model.functions.items()},
    }


def casadi_from_data(data: dict, values: "ParameterValues") -> CasadiModel | None:
    """The stored model with the parameter defaults of ``values``; None if the data is unusable."""
    try:
        functions = _Deserialized(data["functions"])
        names = tuple(data["parameter_names"])
        return CasadiModel(
            name=data["name"], c_name=data["c_name"], state_names=tuple(data["state_names"]),
            state_units=tuple(data["state_units"]), parameter_names=names,
            parameter_defaults=(1.0,) + tuple(float(values[n]) for n in names[1:]),
            outputs=tuple(OutputInfo(*o) for o in data["outputs"]),
            functions=functions, has_scaling=bool(data["has_scaling"]),
            switch_names=tuple(data["switch_names"]), discontinuous=bool(data["discontinuous"]),
        )
    except (KeyError, TypeError, ValueError, RuntimeError):
        return None


class _Deserialized(Mapping):
    """Serialised CasADi functions, each deserialised when first used: a warm run that only calls the compiled
    library needs none of them (39 for the seed model, about 20 ms), nor CasADi itself. The file's checksum was
    verified when it was read, so the texts are the ones that were stored."""

    def __init__(self, texts: dict[str, str]):
        if not all(isinstance(name, str) and isinstance(text, str) for name, text in texts.items()):
            raise TypeError("serialised functions must be text")
        self._texts, self._functions = dict(texts), {}

    def __getitem__(self, name: str):
        if name not in self._functions:
            import casadi as ca

            self._functions[name] = ca.Function.deserialize(self._texts[name])
        return self._functions[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._texts)

    def __len__(self) -> int:
        return len(self._texts)


# --------------------------------------------------------------------------- user .py models

def python_definition(path: Path, execute: "Callable[[Path], ModelDefinition]") -> "ModelDefinition":
    """The definition of a ``.py`` model, without executing the file when it and what it imports are unchanged.

    The first run executes the file (``execute``) and keeps its parameter table, name and summary under the
    hash of its content, with the hashes of the files it imports (modelgen modules outside the derivation
    code, and the user's own modules; the installed packages are in the derivation key by version). A later
    run whose file has that content and whose imports still hash the same gets the definition from the cache:
    its derived stages then load as a built-in's do, without SymPy. The builder executes the file only if a
    stage has to be derived after all.
    """
    from dataclasses import replace

    try:
        content = path.read_bytes()
    except OSError:
        return execute(path)
    manifest = _manifest_path(content)
    data = load_manifest(manifest)
    if data is not None and _dependencies_unchanged(data["dependencies"]):
        try:
            return _definition_from_manifest(data, path, execute)
        except (KeyError, TypeError, ValueError):
            pass
    definition = execute(path)
    if not _default_variant(definition):
        return definition  # its structural variants are code: derived every time, as before
    dependencies = _dependencies(path, content)
    identity = "py:" + hashlib.sha256(json.dumps([hashlib.sha256(content).hexdigest(), dependencies]).encode()
                                      ).hexdigest()
    definition = replace(definition, source=identity)
    rows = [_parameter_row(p) for p in definition.table]
    if all(row is not None for row in rows):
        body = {"format": FORMAT, "name": definition.name, "summary": definition.summary, "model": definition.table.model,
                "table": rows, "dependencies": dependencies, "source": identity}
        try:
            manifest.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(manifest, json.dumps({**body, "sha256": _checksum(body)}).encode())
        except OSError:
            pass
    return definition


def _manifest_path(content: bytes) -> Path:
    key = hashlib.sha256(content + code_fingerprint().encode()).hexdigest()[:24]
    return cache_dir() / "models" / f"pyfile-{key}.json"


def load_manifest(path: Path) -> dict | None:
    """The cache manifest at ``path``, or None when it is missing, unreadable, of another format or fails its checksum.
    """
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("sha256") != _checksum(data):
        return None
    return data


def _default_variant(definition: "ModelDefinition") -> bool:
    from dataclasses import fields

    default = next(f.default for f in fields(definition) if f.name == "variant")
    return definition.variant is default


def _parameter_row(parameter) -> dict | None:
    from dataclasses import asdict

    row = asdict(parameter)
    row["choices"] = list(row["choices"])
    try:
        json.dumps(row)
    except (TypeError, ValueError):
        return None
    return row


def _definition_from_manifest(data: dict, path: Path, execute) -> "ModelDefinition":
    from ..catalog import ModelDefinition
    from ..params import Parameter, ParameterTable

    rows = [Parameter(**{**row, "choices": tuple(row["choices"])}) for row in data["table"]]
    table = ParameterTable(tuple(rows), model=str(data["model"]))

    def build(values):
        return execute(path).build(values)

    return ModelDefinition(str(data["name"]), str(data["summary"]), table, build, source=str(data["source"]))


def _imported_names(content: bytes) -> list[str]:
    import ast

    try:
        tree = ast.parse(content)
    except (SyntaxError, ValueError):
        return []
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
            names += [f"{node.module}.{alias.name}" for alias in node.names]
    return sorted(set(names))


def _dependencies(path: Path, content: bytes) -> list[list[str]]:
    """[file, sha256] of the files the model's imports resolve to: modelgen modules (those outside the
    derivation code, whose hash is in every key already) and the user's own modules beside the file or on the
    path; the standard library and installed packages are left out."""
    import importlib.util
    import sysconfig

    installed = {Path(p).resolve() for p in (sysconfig.get_paths()["stdlib"], sysconfig.get_paths()["purelib"],
                                              sysconfig.get_paths()["platlib"])}
    files: set[Path] = set()
    for name in _imported_names(content):
        parts = name.split(".")
        if parts[0] == "modelgen":
            base = PACKAGE.joinpath(*parts[1:])
            for candidate in (base.with_suffix(".py"), base / "__init__.py"):
                if candidate.is_file():
                    files.add(candidate.resolve())
            continue
        local = path.resolve().parent / f"{parts[0]}.py"
        if local.is_file():
            files.add(local)
            continue
        try:
            spec = importlib.util.find_spec(parts[0])
        except (ImportError, ValueError):
            continue
        origin = Path(spec.origin).resolve() if spec is not None and spec.origin not in (None, "built-in",
                                                                                        "frozen") else None
        if origin is not None and origin.is_file() and not any(root in origin.parents for root in installed):
            files.add(origin)
    in_code = [PACKAGE / entry for entry in CODE]
    kept = [f for f in sorted(files) if not any(f == c or c in f.parents for c in in_code)]
    return [[str(f), hashlib.sha256(f.read_bytes()).hexdigest()] for f in kept]


def _dependencies_unchanged(dependencies) -> bool:
    try:
        return all(hashlib.sha256(Path(file).read_bytes()).hexdigest() == digest for file, digest in dependencies)
    except (OSError, TypeError, ValueError):
        return False
