"""Physical tags shared by the mesh builders and every module that reads their meshes.

Coordinates (all builders, 2-D): ``x[0]`` is r (axisymmetric) or x (planar), ``x[1]`` is z or y.

Tube (``tube``), axisymmetric or planar: fluid 0 ≤ x[0] ≤ R, soft wall R ≤ x[0] ≤ R + h_s,
0 ≤ x[1] ≤ L; the inlet is x[1] = 0 (liquid side), the outlet x[1] = L (ambient side); the flat
initial meniscus is the interior line x[1] = z_m, 0 ≤ x[0] ≤ R; the contact line is the point
(R, z_m). In the planar tube x[0] = 0 is a symmetry line (``SYMMETRY`` is ``AXIS``).

Solid layer (``solid_layer``) reuses the solid's tube vocabulary, so that a solid module needs no
branch between the two: the loaded free surface is ``FREE_SURFACE`` (= ``INTERFACE``), the bonded
surface ``BONDED`` (= ``OUTER_WALL``), the two ends ``SOLID_INLET_END``/``SOLID_OUTLET_END``.
Planar layer: 0 ≤ x ≤ L, 0 ≤ y ≤ h, bonded at y = 0 (bottom), free at y = h (top), inlet end
x = 0 (left), outlet end x = L (right). Axisymmetric layer: the tube's annulus alone.

Box (``box``): one ``FLUID`` cell tag and ``BOTTOM`` (x[1] = 0), ``TOP`` (x[1] = H), ``LEFT``
(x[0] = 0, the axis when axisymmetric), ``RIGHT`` (x[0] = W).
"""

from __future__ import annotations

from enum import IntEnum


class CellTag(IntEnum):
    """Cell (subdomain) tags."""

    FLUID = 1
    SOLID = 2


class FacetTag(IntEnum):
    """Facet tags. Aliases (same value) name the same facets in another setting."""

    AXIS = 11
    SYMMETRY = 11
    INLET = 12
    OUTLET = 13
    INTERFACE = 14
    FREE_SURFACE = 14
    OUTER_WALL = 15
    BONDED = 15
    SOLID_INLET_END = 16
    SOLID_OUTLET_END = 17
    MENISCUS = 18
    BOTTOM = 21
    TOP = 22
    LEFT = 23
    RIGHT = 24


class PointTag(IntEnum):
    """Vertex tags (the mesh's ``point_tags``)."""

    CONTACT_LINE = 31

