"""Every default a ``--help`` text states is the parser's default (the texts are written by hand)."""

from __future__ import annotations

import argparse
import functools
import re

import pytest

from modelgen.cli import build_parser, main
from modelgen.process.errors import ModelgenError
from modelgen.solvers.hb import default_samples

# "(default 200)", "(default: 1e-09)", "default 10)": a stated literal default
NUMBER = r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|\.\d+)"
STATED = re.compile(rf"default:?\s+(?P<value>{NUMBER}(?:,{NUMBER})*|[A-Za-z_][\w-]*)(?=[),;]|$)")


class _Captured(ModelgenError):
    pass


def _used_by(command: str, analysis: str, position: int) -> object:
    """The value a command passes to its analysis when the option is not given (the analysis is stopped there)."""
    import importlib

    module = importlib.import_module(f"modelgen.analyses.{command}")
    seen = {}

    def stop(*args, **kwargs):
        seen["value"] = args[position]
        raise _Captured("captured")

    real = getattr(module, analysis)
    setattr(module, analysis, stop)
    try:
        main([{"hb": "hb", "shooting": "shoot"}[command], "duffing", "--omega-min", "1", "--omega-max", "2"])
    finally:
        setattr(module, analysis, real)
    assert seen.get("value") is not None, f"{command}: {analysis} was not reached"
    return seen["value"]


@functools.lru_cache(maxsize=1)
def _effective_defaults() -> dict[str, object]:
    """Options whose parser default is None and whose value the code fills in: the value it fills in."""
    from modelgen.solvers import continuation

    effective = {"--samples": None,  # a rule in H, checked below
                 "--harmonics": _used_by("hb", "frequency_response", 3),
                 "--steps-per-period": _used_by("shooting", "shooting_response", 3)}
    if hasattr(continuation, "DEFAULT_DS_MAX"):
        effective["--ds-max"] = continuation.DEFAULT_DS_MAX
    return effective


def _options():
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, sub in commands.choices.items():
        for action in sub._actions:
            if action.help and action.option_strings:
                yield name, action


def _stated(action) -> list[str]:
    return [m.group("value") for m in STATED.finditer(action.help % vars(action) if "%" in action.help
                                                      else action.help)]


OPTIONS = list(_options())


@pytest.mark.parametrize("command, action", OPTIONS, ids=[f"{c} {a.option_strings[-1]}" for c, a in OPTIONS])
def test_stated_default_is_the_parser_default(command, action):
    for value in _stated(action):
        if value.startswith("-") and not value[1:2].isdigit():
            continue                            # "(default: --ds-max)": another option's value
        default = action.default
        option = action.option_strings[-1]
        if default is None and value[0].isdigit():
            effective = _effective_defaults()
            assert option in effective, f"{command} {option}: help says default {value}, the parser has None"
            if effective[option] is None:
                continue
            default = effective[option]
        if isinstance(default, bool) or default is None:
            assert value in ("off", "on", "none", "all", "static") or not value[0].isdigit(), \
                f"{command} {action.option_strings[-1]}: help says default {value}, the parser has {default!r}"
            continue
        if isinstance(default, (int, float)):
            assert float(value) == pytest.approx(float(default), rel=1e-12), \
                f"{command} {action.option_strings[-1]}: help says default {value}, the parser has {default!r}"
        else:
            assert value == str(default), \
                f"{command} {action.option_strings[-1]}: help says default {value}, the parser has {default!r}"


def test_some_defaults_are_stated_at_all():
    assert sum(bool(_stated(a)) for _, a in OPTIONS) >= 20


def test_hb_samples_help_states_the_rule_the_code_uses():
    text = next(a.help for c, a in OPTIONS if c == "hb" and "--samples" in a.option_strings)
    assert "4H + 2" in text
    assert [default_samples(h) for h in (1, 10, 31)] == [4 * h + 2 for h in (1, 10, 31)]
