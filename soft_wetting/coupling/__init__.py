"""Dirichlet–Neumann coupling of the fluid and solid modules on interface arrays (numpy + MPI only).

See ``docs/coupling.md`` for the algorithm and the measured iteration counts.
"""

from soft_wetting.coupling.acceleration import (
    IQNILS,
    Accelerator,
    Aitken,
    ConstantRelaxation,
    filtered_qr,
)
from soft_wetting.coupling.dirichlet_neumann import DirichletNeumannCoupler, coupler_from_config
from soft_wetting.coupling.errors import CouplingDivergence, CouplingError, CouplingNotConverged
from soft_wetting.coupling.interface import InterfaceNorm, InterfaceSolver
from soft_wetting.coupling.predictor import (
    ConstantPredictor,
    LinearPredictor,
    NoPredictor,
    Predictor,
    make_predictor,
)
from soft_wetting.coupling.report import CouplingReport, CouplingStepSummary

__all__ = [
    "IQNILS",
    "Accelerator",
    "Aitken",
    "ConstantPredictor",
    "ConstantRelaxation",
    "CouplingDivergence",
    "CouplingError",
    "CouplingNotConverged",
    "CouplingReport",
    "CouplingStepSummary",
    "DirichletNeumannCoupler",
    "InterfaceNorm",
    "InterfaceSolver",
    "LinearPredictor",
    "NoPredictor",
    "Predictor",
    "coupler_from_config",
    "filtered_qr",
    "make_predictor",
]
