"""A graded structured mesh of the solid layer, tagged like `soft_wetting.mesh` (``FacetTag``).

A tensor-product triangle mesh (dolfinx ``create_rectangle`` with its nodes moved onto graded 1-D
node sequences): fine along the wall in a band around the load path and fine in depth under the free
surface, geometric growth outside. It needs no gmsh and is exactly reproducible, which the solid's
tests and the co-moving solve want; the gmsh builder of `soft_wetting.mesh` gives the same tags.

Coordinates: planar 0 ≤ x ≤ L, 0 ≤ y ≤ h_s, bonded at y = 0, free surface y = h_s; axisymmetric
R ≤ r ≤ R + h_s, 0 ≤ z ≤ L, free surface r = R, bonded r = R + h_s. Inlet end s = 0, outlet s = L.
"""

from __future__ import annotations

from dataclasses import dataclass

import soft_wetting._petsc  # noqa: F401

import numpy as np
from dolfinx import mesh as dmesh
from mpi4py import MPI

from soft_wetting.mesh.tags import FacetTag


@dataclass(frozen=True)
class LayerMeshSpec:
    """Sizes in units of ℓ. ``fine_from``/``fine_to``: wall interval kept at ``h_fine``."""

    kind: str = "planar"
    thickness: float = 1.0 / 0.038
    length: float = 8.0 / 0.038
    radius: float = 1.0 / 0.038
    fine_from: float = 0.5 * 8.0 / 0.038 - 1.0
    fine_to: float = 0.5 * 8.0 / 0.038 + 1.0
    h_fine: float = 0.05
    h_coarse: float = 4.0
    depth_fine: float = 1.0
    growth: float = 1.15


def _march(start: float, stop: float, h0: float, h_coarse: float, growth: float) -> list[float]:
    """Nodes after ``start`` up to ``stop``: spacing grows geometrically from h0 to h_coarse."""
    direction = 1.0 if stop > start else -1.0
    total = abs(stop - start)
    nodes, pos, h = [], 0.0, h0
    while pos < total - 1e-12:
        h = min(h * growth, h_coarse)
        pos += h
        nodes.append(pos)
    if len(nodes) > 1 and total - nodes[-2] < 0.5 * h:
        nodes.pop(-2)
    nodes[-1] = total
    return [start + direction * p for p in nodes]


def graded_nodes(lo: float, hi: float, fine_from: float, fine_to: float, h_fine: float,
                 h_coarse: float, growth: float) -> np.ndarray:
    """Sorted 1-D nodes on [lo, hi]: spacing h_fine on [fine_from, fine_to], growing outside."""
    fine_from, fine_to = max(lo, fine_from), min(hi, fine_to)
    n_fine = max(1, int(np.ceil((fine_to - fine_from) / h_fine - 1e-9)))
    core = np.linspace(fine_from, fine_to, n_fine + 1)
    right = _march(fine_to, hi, h_fine, h_coarse, growth) if hi > fine_to else []
    left = _march(fine_from, lo, h_fine, h_coarse, growth) if lo < fine_from else []
    return np.concatenate([np.array(left[::-1]), core, np.array(right)])


def build_layer_mesh(spec: LayerMeshSpec, comm: MPI.Comm = MPI.COMM_WORLD):
    """The layer mesh and its facet tags (FREE_SURFACE, BONDED, SOLID_INLET_END/OUTLET_END)."""
    s_nodes = graded_nodes(0.0, spec.length, spec.fine_from, spec.fine_to, spec.h_fine,
                           spec.h_coarse, spec.growth)
    depth_nodes = graded_nodes(0.0, spec.thickness, 0.0, min(spec.depth_fine, spec.thickness),
                               spec.h_fine, spec.h_coarse, spec.growth)
    ns, nd = len(s_nodes) - 1, len(depth_nodes) - 1
    msh = dmesh.create_rectangle(comm, [np.array([0.0, 0.0]), np.array([1.0, 1.0])], [ns, nd],
                                 cell_type=dmesh.CellType.triangle)
    # The unit-square vertices sit on the grid i/ns, j/nd: map each coordinate piecewise linearly.
    x = msh.geometry.x
    s = np.interp(x[:, 0], np.linspace(0.0, 1.0, ns + 1), s_nodes)
    depth = np.interp(x[:, 1], np.linspace(0.0, 1.0, nd + 1), depth_nodes)
    if spec.kind == "planar":
        x[:, 0], x[:, 1] = s, spec.thickness - depth
    elif spec.kind == "axisymmetric":
        x[:, 0], x[:, 1] = spec.radius + depth, s
    else:
        raise ValueError(f"layer kind {spec.kind!r} not in ('planar', 'axisymmetric')")
    return msh, tag_layer_facets(msh, spec)


def tag_layer_facets(msh, spec: LayerMeshSpec):
    """Tag the four sides of a layer mesh by coordinates."""
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    tol = 1e-8 * max(spec.length, spec.thickness)
    if spec.kind == "planar":
        s_of = lambda x: x[0]  # noqa: E731
        depth_of = lambda x: spec.thickness - x[1]  # noqa: E731
    else:
        s_of = lambda x: x[1]  # noqa: E731
        depth_of = lambda x: x[0] - spec.radius  # noqa: E731
    sides = [
        (FacetTag.FREE_SURFACE, lambda x: np.abs(depth_of(x)) < tol),
        (FacetTag.BONDED, lambda x: np.abs(depth_of(x) - spec.thickness) < tol),
        (FacetTag.SOLID_INLET_END, lambda x: np.abs(s_of(x)) < tol),
        (FacetTag.SOLID_OUTLET_END, lambda x: np.abs(s_of(x) - spec.length) < tol),
    ]
    indices, values = [], []
    for tag, marker in sides:
        facets = dmesh.locate_entities_boundary(msh, fdim, marker)
        indices.append(facets)
        values.append(np.full(facets.size, int(tag), dtype=np.int32))
    idx = np.concatenate(indices)
    val = np.concatenate(values)
    order = np.argsort(idx, kind="stable")
    idx, val = idx[order], val[order]
    # A corner facet cannot belong to two sides; keep the first tag of duplicates.
    idx, first = np.unique(idx, return_index=True)
    return dmesh.meshtags(msh, fdim, idx.astype(np.int32), val[first])
