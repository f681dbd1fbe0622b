"""Solvers: they know residuals and right-hand sides, never gear trains."""
