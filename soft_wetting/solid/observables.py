"""Surface observables of the solid layer: the profile H(s), the ridge, the rotation φ = −∂H/∂s.

H is the displacement of the free surface toward the fluid (planar: d_y, tube: −d_r). The P2 values
on the free-surface dofs are gathered to every rank (a 1-D set, a few thousand numbers), sorted
along the wall; consecutive triples (vertex, midpoint, vertex) are the exact quadratic of each
surface edge, so values and the ridge maximum come from the finite-element field itself.

The rotation φ = −∂H/∂s at the load centre is taken with a fourth-order central difference of the
FE profile over ±δ, ±2δ (``slope_step`` δ, the callers use 0.4 × the load width ε): the pointwise
derivative of a P2 field is discontinuous at vertices, and its value at the centre then depends on
where the centre sits inside an edge (±3 % at h = 0.1ℓ, ±1 % at 0.05ℓ, measured at V = 0.3). The
stencil's own truncation error δ⁴H⁽⁵⁾/30 is below 0.3 % at the paper's parameters (measured
against MODEL §5.4 at h = 0.05ℓ, δ = 0.05ℓ, V = 0.3 and 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import soft_wetting._petsc  # noqa: F401

import numpy as np
from dolfinx import fem

from soft_wetting.mesh.tags import FacetTag
from soft_wetting.solid.forms import surface_orientation


@dataclass(frozen=True)
class RidgeObservables:
    """Scaled observables of one surface profile (lengths in ℓ, rotation in radians)."""

    phi_rad: float  # −∂H/∂s at the load centre
    height_at_centre: float  # H(s_c)
    ridge_height: float  # max H
    ridge_lag: float  # position of the maximum relative to the load centre (negative: behind)

    def as_metrics(self) -> dict[str, float]:
        return {"phi_rad": self.phi_rad, "phi_deg": float(np.degrees(self.phi_rad)),
                "height_at_centre_over_ell": self.height_at_centre,
                "ridge_height_over_ell": self.ridge_height,
                "ridge_lag_over_ell": self.ridge_lag}


class SurfaceProfile:
    """The free-surface dofs of a P2 displacement space and the profile H(s) on them."""

    def __init__(self, V0: fem.FunctionSpace, facet_tags, kind: str,
                 surface_tag: int = int(FacetTag.FREE_SURFACE),
                 orientation: str | None = None) -> None:
        msh = V0.mesh
        self.comm = msh.comm
        fdim = msh.topology.dim - 1
        facets = facet_tags.find(surface_tag)
        blocks = fem.locate_dofs_topological(V0, fdim, facets)
        n_owned = V0.dofmap.index_map.size_local
        self.blocks = np.sort(blocks[blocks < n_owned])  # owned only: each dof counted once
        self.bs = V0.dofmap.index_map_bs
        along_wall = surface_orientation(kind, orientation) == "wall"  # else: a flat layer
        wall = 1 if along_wall else 0
        self.normal_component = 0 if along_wall else 1
        self.normal_sign = -1.0 if along_wall else 1.0
        coords = V0.tabulate_dof_coordinates()[self.blocks, wall]
        all_s = np.concatenate(self.comm.allgather(coords))
        self.order = np.argsort(all_s, kind="stable")
        self.s = all_s[self.order]
        if self.s.size % 2 != 1:
            raise ValueError("free-surface dofs are not a P2 line (vertex, midpoint, …, vertex)")

    def interface_dofs(self) -> np.ndarray:
        """Unrolled local indices (block·bs + component) of the owned free-surface dofs."""
        return (self.blocks[:, None] * self.bs + np.arange(self.bs)[None, :]).ravel()

    def values(self, d: fem.Function) -> np.ndarray:
        """H at the sorted surface points (the same array on every rank)."""
        local = self.normal_sign * d.x.array[self.blocks * self.bs + self.normal_component]
        return np.concatenate(self.comm.allgather(local))[self.order]

    def tangential_values(self, d: fem.Function) -> np.ndarray:
        """The displacement along the wall (+s) at the sorted surface points (every rank)."""
        local = d.x.array[self.blocks * self.bs + (1 - self.normal_component)]
        return np.concatenate(self.comm.allgather(local))[self.order]

    def observables(self, d: fem.Function, centre: float,
                    slope_step: float | None = None) -> RidgeObservables:
        """Observables at load centre ``centre``; ``slope_step`` δ (None: pointwise slope)."""
        H = self.values(d)
        if slope_step:
            slope = central_slope(self.s, H, centre, slope_step)
        else:
            slope = slope_at(self.s, H, centre)
        return RidgeObservables(phi_rad=-slope,
                                height_at_centre=value_at(self.s, H, centre),
                                ridge_height=ridge_maximum(self.s, H)[1],
                                ridge_lag=ridge_maximum(self.s, H)[0] - centre)


def _edge_quadratic(s: np.ndarray, H: np.ndarray, k: int) -> tuple[np.ndarray, float]:
    """Coefficients of the quadratic through the three P2 nodes of surface edge k, in the local
    coordinate s − s_mid (centred, so that tiny edges far from the origin stay well conditioned)."""
    i = 2 * k
    mid = float(s[i + 1])
    return np.polyfit(s[i:i + 3] - mid, H[i:i + 3], 2), mid


def _edges_at(s: np.ndarray, point: float) -> list[int]:
    vertices = s[::2]
    n_edges = vertices.size - 1
    k = int(np.clip(np.searchsorted(vertices, point) - 1, 0, n_edges - 1))
    tol = 1e-9 * max(1.0, abs(point))
    edges = [k]
    if abs(vertices[k + 1] - point) < tol and k + 1 < n_edges:
        edges.append(k + 1)
    if abs(vertices[k] - point) < tol and k > 0:
        edges.append(k - 1)
    return edges


def slope_at(s: np.ndarray, H: np.ndarray, point: float) -> float:
    """∂H/∂s at ``point`` from the edge quadratic (mean of both sides at a vertex)."""
    slopes = []
    for k in _edges_at(s, point):
        c, mid = _edge_quadratic(s, H, k)
        slopes.append(np.polyval(np.polyder(c), point - mid))
    return float(np.mean(slopes))


def central_slope(s: np.ndarray, H: np.ndarray, point: float, step: float) -> float:
    """Fourth-order central difference of the FE profile at ``point`` with spacing ``step``."""
    def f(x: float) -> float:
        return value_at(s, H, x)
    return (8.0 * (f(point + step) - f(point - step))
            - (f(point + 2 * step) - f(point - 2 * step))) / (12.0 * step)


def value_at(s: np.ndarray, H: np.ndarray, point: float) -> float:
    c, mid = _edge_quadratic(s, H, _edges_at(s, point)[0])
    return float(np.polyval(c, point - mid))


def ridge_maximum(s: np.ndarray, H: np.ndarray) -> tuple[float, float]:
    """(position, height) of max H, refined on the quadratics of the edges around the top node."""
    i = int(np.argmax(H))
    best = (float(s[i]), float(H[i]))
    n_edges = (s.size - 1) // 2
    for k in {max(0, min(n_edges - 1, (i - 1) // 2)), max(0, min(n_edges - 1, i // 2))}:
        c, mid = _edge_quadratic(s, H, k)
        if c[0] < 0:
            x = mid - c[1] / (2 * c[0])
            if s[2 * k] <= x <= s[2 * k + 2]:
                h = float(np.polyval(c, x - mid))
                if h > best[1]:
                    best = (float(x), h)
    return best



def current_slope(s: np.ndarray, H: np.ndarray, U: np.ndarray, point: float,
                  step: float) -> float:
    """Slope dy/dx of the *deformed* surface x = s + U(s), y = H(s) at the material point
    ``point``: H′/(1 + U′), both with the fourth-order central difference of `central_slope`
    (the pointwise P2 derivative jumps at vertices). With U = 0 it is the linear slope H′."""
    return central_slope(s, H, point, step) / (1.0 + central_slope(s, U, point, step))
