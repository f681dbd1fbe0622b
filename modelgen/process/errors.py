"""User-facing errors: each carries a one-line message the CLI prints as is."""

from __future__ import annotations


class ModelgenError(Exception):
    """A problem with the user's input or a failed computation, explained in one line."""


class ModelDefinitionError(ModelgenError):
    """The model description (topology, parameters, Lagrangian) is invalid."""


class ParameterError(ModelgenError):
    """An unknown parameter name or an invalid parameter value."""


class ConversionError(ModelgenError):
    """A SymPy expression contains a node the CasADi converter has no rule for."""


class BuildError(ModelgenError):
    """Generating, compiling or loading C code failed."""


class SolveError(ModelgenError):
    """A numerical solve (Newton, eigenvalues) did not succeed."""
