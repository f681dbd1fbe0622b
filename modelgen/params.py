"""Model parameters: canonical names, units, defaults, validation and user overrides."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Literal, Mapping

from .process.errors import ParameterError

if TYPE_CHECKING:
    import sympy as sp

Value = float | int | str
Kind = Literal["real", "int", "choice"]


@dataclass(frozen=True)
class Parameter:
    """One named model parameter.

    ``inherits`` names another parameter whose value this one takes unless the user
    sets it (per-element overrides of a global value). ``int`` and ``choice``
    parameters are structural: they change the equations, not just their values.
    """

    name: str
    default: Value | None
    unit: str
    description: str
    kind: Kind = "real"
    choices: tuple[str, ...] = ()
    inherits: str | None = None
    lower: float | None = None
    lower_open: bool = False
    upper: float | None = None
    upper_open: bool = False

    @property
    def structural(self) -> bool:
        """Whether the parameter changes the equations' structure (not a real value)."""
        return self.kind != "real"

    def symbol(self) -> "sp.Symbol":
        """The SymPy symbol standing for this parameter in the equations."""
        import sympy as sp

        if self.lower is not None and self.lower >= 0 and self.lower_open:
            return sp.Symbol(self.name, positive=True)
        if self.lower is not None and self.lower >= 0:
            return sp.Symbol(self.name, nonnegative=True)
        return sp.Symbol(self.name, real=True)

    def parse(self, raw: Value) -> Value:
        """Convert and validate a user-supplied value."""
        if self.kind == "choice":
            text = str(raw)
            if text not in self.choices:
                raise ParameterError(
                    f"parameter '{self.name}' must be one of {', '.join(self.choices)}, got '{text}'"
                )
            return text
        try:
            number = float(raw)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter '{self.name}' needs a number, got '{raw}'") from None
        if not math.isfinite(number):
            raise ParameterError(f"parameter '{self.name}' must be finite, got '{raw}'")
        if self.kind == "int":
            if number != int(number):
                raise ParameterError(f"parameter '{self.name}' needs an integer, got '{raw}'")
            number = int(number)
        self._check_bounds(number)
        return number

    def _check_bounds(self, number: float) -> None:
        if self.lower is not None:
            bad = number <= self.lower if self.lower_open else number < self.lower
            if bad:
                relation = ">" if self.lower_open else ">="
                raise ParameterError(
                    f"parameter '{self.name}' ({self.description}) must be {relation} {self.lower:g} {self.unit}".rstrip()
                    + f", got {number:g}"
                )
        if self.upper is not None:
            bad = number >= self.upper if self.upper_open else number > self.upper
            if bad:
                relation = "<" if self.upper_open else "<="
                raise ParameterError(
                    f"parameter '{self.name}' ({self.description}) must be {relation} {self.upper:g} {self.unit}".rstrip()
                    + f", got {number:g}"
                )


def positive(name: str, default: float, unit: str, description: str, **kw) -> Parameter:
    """A real parameter that must be strictly positive."""
    return Parameter(name, default, unit, description, lower=0.0, lower_open=True, **kw)


def nonnegative(name: str, default: float, unit: str, description: str, **kw) -> Parameter:
    """A real parameter that must be zero or positive."""
    return Parameter(name, default, unit, description, lower=0.0, **kw)


def fraction(name: str, default: float | None, description: str, **kw) -> Parameter:
    """A dimensionless real parameter in [0, 1) (a stiffness variation coefficient)."""
    return Parameter(name, default, "", description, lower=0.0, upper=1.0, upper_open=True, **kw)


@dataclass(frozen=True)
class ParameterValues:
    """Resolved parameter values of one model instance."""

    table: "ParameterTable"
    explicit: Mapping[str, Value] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Value:
        parameter = self.table[name]
        if name in self.explicit:
            return self.explicit[name]
        if parameter.inherits is not None:
            return self[parameter.inherits]
        if parameter.default is None:
            raise ParameterError(f"parameter '{name}' has no default and was not set")
        return parameter.default

    def is_set(self, name: str) -> bool:
        """Whether ``name`` was given explicitly (not a default or inherited value)."""
        return name in self.explicit

    def symbol(self, name: str) -> "sp.Symbol":
        """Symbol carrying this parameter's value: an inherited parameter that the
        user did not set is represented by its parent's symbol, so a change of the
        parent moves every element that follows it."""
        return self.table[self.symbol_name(name)].symbol()

    def symbol_name(self, name: str) -> str:
        """Name of the parameter whose symbol carries ``name``'s value (see :meth:`symbol`)."""
        parameter = self.table[name]
        if parameter.inherits is not None and name not in self.explicit:
            return self.symbol_name(parameter.inherits)
        return name

    def numeric(self) -> dict[str, float]:
        """Values of all real parameters by name."""
        return {p.name: float(self[p.name]) for p in self.table if p.kind == "real"}


@dataclass(frozen=True)
class ParameterTable:
    """Ordered parameter declarations of one model."""

    parameters: tuple[Parameter, ...]
    model: str = "model"

    def __post_init__(self) -> None:
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise ParameterError(f"duplicate parameter names in model '{self.model}'")
        object.__setattr__(self, "_by_name", MappingProxyType({p.name: p for p in self.parameters}))

    def __iter__(self):
        return iter(self.parameters)

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Parameter:
        try:
            return self._by_name[name]
        except KeyError:
            known = ", ".join(p.name for p in self.parameters)
            raise ParameterError(
                f"unknown parameter '{name}' for model '{self.model}' (known: {known})"
            ) from None

    def resolve(self, overrides: Mapping[str, Value] | None = None) -> ParameterValues:
        """Validate user overrides (and what inherits from them) and return the resolved values.

        Real defaults must be finite: a topology file's numbers are defaults, and NaN or infinity there must
        end in a one-line error as on the command line (their ranges are the topology's to check).
        """
        explicit = {name: self[name].parse(raw) for name, raw in (overrides or {}).items()}
        values = ParameterValues(self, MappingProxyType(explicit))
        for parameter in self.parameters:
            if parameter.name in explicit:
                continue
            if parameter.inherits is not None:
                parameter.parse(values[parameter.name])
            elif parameter.kind == "real" and isinstance(parameter.default, (int, float)) \
                    and not math.isfinite(parameter.default):
                raise ParameterError(f"{parameter.description} ('{parameter.name}') must be a finite number, "
                                     f"got {parameter.default}")
        return values


def parse_assignments(assignments: list[str] | tuple[str, ...]) -> dict[str, str]:
    """Parse ``NAME=VALUE`` strings from the command line."""
    result: dict[str, str] = {}
    for item in assignments:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise ParameterError(f"--set expects NAME=VALUE, got '{item}'")
        result[name.strip()] = value.strip()
    return result


def load_parameter_file(path: str | Path) -> dict[str, Value]:
    """Read parameter overrides from a TOML file of ``name = value`` lines.

    A ``[parameters]`` table is accepted as well, so a parameter file can be the
    output of ``modelgen params --toml``.
    """
    data = read_toml(path)
    if "parameters" in data and isinstance(data["parameters"], dict):
        data = data["parameters"]
    result: dict[str, Value] = {}
    for name, value in data.items():
        if isinstance(value, dict) and "value" in value:
            value = value["value"]
        if not isinstance(value, (int, float, str)) or isinstance(value, bool):
            raise ParameterError(f"{path}: parameter '{name}' must be a number or a string")
        result[name] = value
    return result


def read_toml(path: str | Path) -> dict:
    """Read a TOML file, turning every failure into a one-line error."""
    import tomllib  # only parameter and topology files need it, not a warm start on a built-in model

    path = Path(path)
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ParameterError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ParameterError(f"{path}: is a directory, not a TOML file") from None
    except UnicodeDecodeError:
        raise ParameterError(f"{path}: not a text (UTF-8) file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: malformed TOML: {exc}") from None
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read: {exc.strerror}") from None
