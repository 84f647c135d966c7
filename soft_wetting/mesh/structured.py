"""Structured rectangles with the project's facet tags, for tests and quick studies.

The gmsh builders of `soft_wetting.mesh` make the graded production meshes; this one makes a
uniform (optionally z-graded) triangle mesh of [0, W] × [0, H] in seconds, tagged with
`soft_wetting.mesh.tags.FacetTag`: x[0] = 0 AXIS, x[0] = W INTERFACE (the wall), x[1] = 0 INLET,
x[1] = H OUTLET.
"""

from __future__ import annotations

import soft_wetting._petsc  # noqa: F401

import numpy as np
from dolfinx import mesh as dmesh
from mpi4py import MPI

from soft_wetting.mesh.tags import FacetTag


def tube_rectangle(comm: MPI.Comm, width: float, height: float, n_x: int, n_y: int,
                   diagonal: str = "crossed", y_grading=None):
    """A tagged rectangle mesh; `y_grading` maps [0, 1] → [0, 1] monotonically (None: uniform)."""
    cell_diag = {"crossed": dmesh.DiagonalType.crossed, "right": dmesh.DiagonalType.right,
                 "left": dmesh.DiagonalType.left}[diagonal]
    msh = dmesh.create_rectangle(comm, [np.array([0.0, 0.0]), np.array([1.0, 1.0])],
                                 [n_x, n_y], dmesh.CellType.triangle, diagonal=cell_diag)
    x = msh.geometry.x
    y = x[:, 1].copy()
    if y_grading is not None:
        y = y_grading(y)
    x[:, 0] *= width
    x[:, 1] = y * height
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    tol = 1e-10 * max(width, height)
    pieces = []
    for tag, marker in (
            (FacetTag.AXIS, lambda p: np.isclose(p[0], 0.0, atol=tol)),
            (FacetTag.INTERFACE, lambda p: np.isclose(p[0], width, atol=tol)),
            (FacetTag.INLET, lambda p: np.isclose(p[1], 0.0, atol=tol)),
            (FacetTag.OUTLET, lambda p: np.isclose(p[1], height, atol=tol))):
        facets = dmesh.locate_entities_boundary(msh, tdim - 1, marker)
        pieces.append((facets, np.full(facets.size, int(tag), dtype=np.int32)))
    facets = np.concatenate([p[0] for p in pieces])
    values = np.concatenate([p[1] for p in pieces])
    # a corner facet never lies on two sides, so the facets are unique
    order = np.argsort(facets)
    tags = dmesh.meshtags(msh, tdim - 1, facets[order].astype(np.int32), values[order])
    return msh, tags


def band_grading(center: float, half_width: float, fine_fraction: float):
    """A monotone map [0, 1] → [0, 1] that puts `fine_fraction` of the cells into the band
    |y - center| < half_width (coordinates as fractions of the height)."""
    lo, hi = max(center - half_width, 0.0), min(center + half_width, 1.0)
    band = hi - lo
    rest = 1.0 - band
    f = fine_fraction
    # knots in the computational coordinate s: below band, band, above band
    s_lo = (1.0 - f) * (lo / rest) if rest > 0 else 0.0
    s_hi = s_lo + f

    def grade(s: np.ndarray) -> np.ndarray:
        return np.interp(s, [0.0, s_lo, s_hi, 1.0], [0.0, lo, hi, 1.0])

    return grade
