"""Composite Gauss-Legendre rules on log-spaced panels, with an embedded error estimate.

The ridge integrands of MODEL §5.3-5.4 are smooth on (0, ∞) but have features on several scales
(the layer thickness Q ~ α_s, the elastocapillary length Q ~ 1, the viscous length Q ~ 1/(2V), the
traction width Q ~ 1/ε). Log-spaced panels resolve all of them without knowing which matters. Each
integral is evaluated twice: with n nodes per panel (the coarse rule) and with n nodes on each half
of every panel (the fine rule). The fine value is returned and |fine − coarse| is reported as the
error estimate (the ridge module adds a tail bound and a round-off floor); that is the coarse rule's
error, so it bounds the fine rule's error generously.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True, slots=True)
class QuadratureSettings:
    """Controls of the composite rule (defaults reach ~1e-12 relative on the ridge integrands).

    points_per_panel: Gauss-Legendre nodes per panel of the coarse rule.
    panels_per_decade: log-spaced panels per factor 10 in Q.
    q_min_factor: the log panels start at this fraction of the smallest physical wavenumber
        (min(1, α_s, 1/(1+2V))); [0, q_min] is one more panel.
    tail_tolerance: the upper end Q_max is where the normalised traction transform drops to this.
    phase_per_panel: for oscillatory integrands (profiles), the largest phase Q·|ξ| a panel spans.
    """

    points_per_panel: int = 16
    panels_per_decade: int = 6
    q_min_factor: float = 1e-4
    tail_tolerance: float = 1e-16
    phase_per_panel: float = 6.0

    def __post_init__(self) -> None:
        if self.points_per_panel < 2 or self.panels_per_decade < 1:
            raise ValueError("need at least 2 points per panel and 1 panel per decade")
        if not (0.0 < self.q_min_factor < 1.0 and 0.0 < self.tail_tolerance < 1.0):
            raise ValueError("q_min_factor and tail_tolerance must lie in (0, 1)")
        if self.phase_per_panel <= 0.0:
            raise ValueError("phase_per_panel must be positive")


@lru_cache(maxsize=32)
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    nodes, weights = np.polynomial.legendre.leggauss(n)
    nodes.setflags(write=False)
    weights.setflags(write=False)
    return nodes, weights


def panel_breaks(q_min: float, q_max: float, panels_per_decade: int,
                 extra_breaks: tuple[float, ...] = (), max_width: float = np.inf) -> np.ndarray:
    """Breakpoints 0, q_min, log-spaced up to q_max, plus `extra_breaks`, no panel wider than
    `max_width` (panels are split evenly to meet it)."""
    if not 0.0 < q_min < q_max:
        raise ValueError(f"need 0 < q_min < q_max, got {q_min}, {q_max}")
    n_log = max(1, int(np.ceil(panels_per_decade * np.log10(q_max / q_min))))
    breaks = np.concatenate(([0.0], np.geomspace(q_min, q_max, n_log + 1),
                             [b for b in extra_breaks if 0.0 < b < q_max]))
    breaks = np.unique(breaks)
    if np.isfinite(max_width):
        pieces = [breaks[:1]]
        for a, b in zip(breaks[:-1], breaks[1:], strict=True):
            m = max(1, int(np.ceil((b - a) / max_width)))
            pieces.append(np.linspace(a, b, m + 1)[1:])
        breaks = np.concatenate(pieces)
    return breaks


def composite_nodes(breaks: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the n-point Gauss-Legendre rule on every panel between breakpoints."""
    x, w = _gauss_legendre(n)
    a = breaks[:-1, None]
    half = 0.5 * (breaks[1:, None] - a)
    nodes = a + half * (x[None, :] + 1.0)
    weights = half * w[None, :]
    return nodes.ravel(), weights.ravel()


@dataclass(frozen=True, slots=True)
class RulePair:
    """The coarse rule and the fine rule (each panel halved) on the same breakpoints."""

    coarse_nodes: np.ndarray
    coarse_weights: np.ndarray
    fine_nodes: np.ndarray
    fine_weights: np.ndarray

    @property
    def evaluations(self) -> int:
        return self.coarse_nodes.size + self.fine_nodes.size


def rule_pair(breaks: np.ndarray, n: int) -> RulePair:
    """Build the coarse/fine pair used for the value (fine) and the error estimate (difference)."""
    mid = 0.5 * (breaks[:-1] + breaks[1:])
    fine_breaks = np.empty(2 * breaks.size - 1)
    fine_breaks[0::2] = breaks
    fine_breaks[1::2] = mid
    xc, wc = composite_nodes(breaks, n)
    xf, wf = composite_nodes(fine_breaks, n)
    return RulePair(xc, wc, xf, wf)
