"""Errors of the coupling iteration; both carry the step's :class:`CouplingReport` as ``report``."""

from __future__ import annotations

from soft_wetting.coupling.report import CouplingReport
from soft_wetting.errors import SolverError

__all__ = ["CouplingDivergence", "CouplingError", "CouplingNotConverged"]


class CouplingError(SolverError):
    """The Dirichlet–Neumann iteration of a step failed; nothing of the step was accepted."""

    def __init__(self, message: str, report: CouplingReport) -> None:
        super().__init__(message)
        self.report = report


class CouplingDivergence(CouplingError):
    """The residual became NaN/inf or grew steadily: a smaller Δt or another scheme is needed."""


class CouplingNotConverged(CouplingError):
    """max_iterations were spent without meeting the tolerances."""
