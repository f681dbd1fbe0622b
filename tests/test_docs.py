"""The documentation is tested without Sphinx: docstrings, the API and CLI references, the doctest blocks.

The full build (``python -m sphinx -W -b html docs docs/_build/html``, the gallery
executed) and Sphinx's doctest builder run in ``.ci/run``; these checks are the
fast part, in the test suite.
"""

from __future__ import annotations

import ast
import doctest
import importlib
import inspect
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import modelgen

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

import modelgen_reference  # noqa: E402  (docs/_ext: the generated reference pages' text)

NOT_PUBLIC = {"modelgen.__main__"}


def public_modules() -> list[str]:
    """Every importable module of the package whose dotted name has no part starting with ``_``."""
    names = [m.name for m in pkgutil.walk_packages(modelgen.__path__, "modelgen.")]
    return sorted(n for n in names if n not in NOT_PUBLIC and not any(p.startswith("_") for p in n.split(".")[1:]))


def _has_own_docstring(obj: object) -> bool:
    doc = obj.__doc__
    if not doc or not doc.strip():
        return False
    # a dataclass without a docstring gets its signature as __doc__
    return not (inspect.isclass(obj) and doc.startswith(f"{obj.__name__}("))


def _method_doc(cls: type, name: str) -> str | None:
    """The docstring of the method, property, class or static method ``name`` of ``cls``, or of the member of a
    base class it overrides (as autodoc shows it)."""
    for owner in cls.__mro__:
        member = vars(owner).get(name)
        if member is None:
            continue
        if isinstance(member, (classmethod, staticmethod)):
            member = member.__func__
        member = getattr(member, "fget", None) or getattr(member, "func", None) or member  # property, cached_property
        if (member.__doc__ or "").strip():
            return member.__doc__
    return None


def _undocumented_methods(cls: type) -> list[str]:
    """Public methods, properties, class and static methods ``cls`` defines without a docstring (their own or
    the overridden one's); a dataclass field with a callable default is not a method."""
    fields = getattr(cls, "__dataclass_fields__", {})
    missing = []
    for name, member in vars(cls).items():
        if name.startswith("_") or name in fields:
            continue
        if isinstance(member, (classmethod, staticmethod)):
            member = member.__func__
        member = getattr(member, "fget", None) or getattr(member, "func", None) or member
        if inspect.isfunction(member) and not _method_doc(cls, name):
            missing.append(f"{cls.__name__}.{name}")
    return missing


def undocumented_in(module) -> set[str]:
    """What a module lacks: ``<module>`` (its docstring), every public function and class defined in it without a
    docstring, and every public method of those classes without one (``Class.method``)."""
    missing = set() if (module.__doc__ or "").strip() else {"<module>"}
    for attr, obj in vars(module).items():
        if attr.startswith("_") or not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if getattr(obj, "__module__", None) != module.__name__:
            continue
        if not _has_own_docstring(obj):
            missing.add(attr)
        if inspect.isclass(obj):
            missing.update(_undocumented_methods(obj))
    return missing


def undocumented() -> set[tuple[str, str]]:
    """(module, name) of every public module, function, class and method of one without a docstring."""
    return {(name, attr) for name in public_modules() for attr in undocumented_in(importlib.import_module(name))}


def test_every_public_module_function_class_and_method_has_a_docstring():
    found = undocumented()
    missing = sorted(found)
    assert not missing, "no docstring: " + ", ".join(f"{m}.{n}" for m, n in missing)


def test_the_docstring_check_sees_a_missing_docstring(tmp_path, monkeypatch):
    """The check itself: a module's undocumented function, dataclass, method, property and class method are
    reported, name by name; an override of a documented method and a dataclass's callable field are not."""
    package = tmp_path / "modelgen_probe"
    package.mkdir()
    (package / "__init__.py").write_text('"""Probe."""\n')
    (package / "thing.py").write_text(
        '"""A module."""\nfrom dataclasses import dataclass\nfrom functools import cached_property\n\n'
        'def documented():\n    """Yes."""\n\ndef bare():\n    pass\n\n'
        '@dataclass\nclass Record:\n    x: int\n    f: object = lambda: 0\n\n'
        '    def bare_method(self):\n        pass\n\n'
        '    def documented_method(self):\n        """Yes."""\n\n'
        '    @property\n    def bare_property(self):\n        return 1\n\n'
        '    @cached_property\n    def bare_cached(self):\n        return 1\n\n'
        '    @classmethod\n    def bare_classmethod(cls):\n        pass\n\n'
        '    def _private(self):\n        pass\n\n'
        'class Child(Record):\n    """Documented."""\n\n'
        '    def documented_method(self):\n        return 2\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("modelgen_probe.thing")
    assert undocumented_in(module) == {"bare", "Record", "Record.bare_method", "Record.bare_property",
                                       "Record.bare_cached", "Record.bare_classmethod"}


def test_every_public_module_is_in_the_api_reference():
    text = (DOCS / "reference" / "api.rst").read_text()
    listed = set(re.findall(r"^\s+(modelgen(?:\.\w+)+)\s*$", text, re.M))
    missing = [m for m in public_modules() if m not in listed]
    assert not missing, f"add to docs/reference/api.rst: {missing}"
    gone = sorted(m for m in listed if m.count(".") and m not in public_modules()
                  and not hasattr(modelgen, m.split(".", 1)[1]))
    assert not gone, f"listed in docs/reference/api.rst but not a public module: {gone}"


def _help_verbs() -> list[str]:
    """The verbs ``modelgen --help`` prints, read from the real command's output."""
    out = subprocess.run([sys.executable, "-m", "modelgen", "--help"], capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout
    match = re.search(r"\{([a-z,-]+)\}", out)
    assert match, out
    return match.group(1).split(",")


def test_every_verb_of_modelgen_help_is_in_the_cli_reference():
    verbs = _help_verbs()
    assert {"hb", "shoot", "map", "boundary", "export", "rerun"} <= set(verbs)
    lines = modelgen_reference.cli_lines()
    titles = [lines[i] for i in range(len(lines) - 1) if set(lines[i + 1]) == {"-"}]
    assert titles == [f"modelgen {verb}" for verb in verbs]
    assert ".. modelgen-cli::" in (DOCS / "reference" / "cli.rst").read_text()


def test_the_cli_reference_lists_every_option_of_every_verb():
    from modelgen.cli import build_parser

    verbs, _ = modelgen_reference.subparsers(build_parser())
    text = "\n".join(modelgen_reference.cli_lines())
    sections = dict(zip(verbs, re.split(r"^\.\. _cli-[a-z-]+:$", text, flags=re.M)[1:]))
    for verb, parser in verbs.items():
        for action in parser._actions:
            for option in action.option_strings:
                if option not in ("-h", "--help"):
                    assert f"``{option}" in sections[verb], f"modelgen {verb} {option}"


def test_the_model_reference_lists_every_parameter_of_every_built_in_model():
    from modelgen.catalog import BUILTIN

    text = "\n".join(modelgen_reference.parameter_lines())
    for name, definition in BUILTIN.items():
        section = text.split(f".. _model-{name}:", 1)[1].split(".. _model-", 1)[0]
        for parameter in definition.table:
            assert f"``{parameter.name}``" in section, (name, parameter.name)


def test_the_topology_reference_lists_every_section_and_field():
    from modelgen.symbolic.topology_file import FIELDS

    text = "\n".join(modelgen_reference.topology_field_lines())
    for section, (required, optional) in FIELDS.items():
        row = text.split(f"``[[{section}]]``", 1)[1].split("* - ", 1)[0]
        for field in required | optional:
            assert f"``{field}``" in row, (section, field)


def _pages() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts and "gallery" not in p.parts)


def test_python_examples_with_prompts_are_doctests():
    """A ``>>>`` example outside a doctest block would never run: every one is in a ``{doctest}`` block."""
    for page in _pages():
        for block in re.findall(r"```(\w*)\n(.*?)```", page.read_text(), re.S):
            assert ">>>" not in block[1], f"{page.relative_to(ROOT)}: a >>> example in a ```{block[0]} block"


def test_the_doctest_blocks_of_the_docs_run():
    """The ``{doctest}`` blocks of every page, run by the standard library (Sphinx's doctest builder runs them in
    CI as well)."""
    pages = [(p, re.findall(r"```\{doctest\}\n(.*?)```", p.read_text(), re.S)) for p in _pages()]
    pages = [(p, blocks) for p, blocks in pages if blocks]
    assert pages, "no doctest blocks found"
    for page, blocks in pages:
        test = doctest.DocTestParser().get_doctest("\n".join(blocks), {}, page.name, str(page), 0)
        runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
        runner.run(test)
        assert runner.failures == 0 and runner.tries > 0, f"{page.relative_to(ROOT)}: {runner.failures} failed"


def test_gallery_scripts_have_a_title_and_compile():
    scripts = sorted((DOCS / "examples").glob("plot_*.py"))
    assert len(scripts) >= 6
    for script in scripts:
        tree = ast.parse(script.read_text())
        doc = ast.get_docstring(tree) or ""
        title, underline = (doc.splitlines() + ["", ""])[:2]
        assert title and set(underline) == {"="}, f"{script.name}: needs a title and an === underline"


@pytest.mark.parametrize("page", ["getting-started.md", "tutorials/index.md", "reference/index.md",
                                  "theory/index.md", "benchmarks.md", "validation.md", "changelog.md"])
def test_the_pages_of_the_site_exist_and_are_in_a_toctree(page):
    assert (DOCS / page).is_file()
    toctrees = " ".join(re.findall(r"```\{toctree\}(.*?)```", (DOCS / "index.md").read_text(), re.S))
    top = page.removesuffix(".md")
    assert top in toctrees.split() or top.split("/")[0] + "/index" in toctrees.split()


def test_the_readme_links_resolve_to_files_of_the_repository():
    """The README is the front page: every relative link and image it has points at a file that exists."""
    readme = (ROOT / "README.md").read_text()
    targets = [t.split("#", 1)[0] for t in re.findall(r"\]\(([^)\s]+)\)", readme)]
    local = [t for t in targets if t and not re.match(r"[a-z]+://", t)]
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README.md links to missing files: {missing}"
