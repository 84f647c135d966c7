"""Target cell sizes: fine near features (contact line, meniscus, wall), graded to the bulk size.

The size at a point is ``min(bulk, min_f(size_f + grading * max(d_f - band_f, 0)))`` over the
features f, with d_f the exact distance to the feature. The same function drives gmsh (as its size
callback, so separately meshed fluid and solid get the same sizes) and is available vectorised to
check a mesh against it. A linear growth with slope ``grading`` makes neighbouring cells differ by a
factor of about ``1 + grading``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True, slots=True)
class MeshSizes:
    """Cell sizes in units of ℓ = γ_s/G0.

    Attributes:
        contact_line: size within ``refine_radius`` of the contact line (or load point).
        interface: size along the meniscus line, within ``interface_band`` of it.
        wall: size on the soft wall (fluid–solid interface or free surface).
        bulk: size far from everything (the largest size anywhere).
        refine_radius: radius around the contact line kept at ``contact_line``.
        interface_band: half-width of the band around the meniscus kept at ``interface``.
        grading: size increase per unit distance outside the fine regions.
        travel: how far ahead (+z) of its initial position the meniscus is expected to move; the
            contact-line and meniscus refinement cover that whole path (lab frame).
    """

    contact_line: float = 0.05
    interface: float = 0.05
    wall: float = 0.2
    bulk: float = 2.0
    refine_radius: float = 3.0
    interface_band: float = 0.5
    grading: float = 0.25
    travel: float = 0.0

    def __post_init__(self) -> None:
        for name in ("contact_line", "interface", "wall", "bulk", "grading"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"mesh size {name} = {getattr(self, name)!r} must be > 0")
        for name in ("refine_radius", "interface_band", "travel"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"mesh {name} = {getattr(self, name)!r} must be >= 0")

    @classmethod
    def uniform(cls, size: float) -> MeshSizes:
        """The same size everywhere."""
        return cls(contact_line=size, interface=size, wall=size, bulk=size)


@dataclass(frozen=True, slots=True)
class _Feature:
    """A point, segment or circle with its fine size and the band kept at that size."""

    shape: str  # "segment" (a point is a zero-length segment) or "circle"
    data: tuple[float, ...]
    size: float
    band: float


@dataclass(frozen=True, slots=True)
class SizeField:
    """The graded minimum over features; callable at one point, `evaluate` on many."""

    bulk: float
    grading: float
    features: tuple[_Feature, ...] = field(default_factory=tuple)

    def with_point(self, x: float, y: float, size: float, band: float) -> SizeField:
        return self._add(_Feature("segment", (x, y, x, y), size, band))

    def with_segment(self, a: tuple[float, float], b: tuple[float, float], size: float,
                     band: float = 0.0) -> SizeField:
        return self._add(_Feature("segment", (*a, *b), size, band))

    def with_circle(self, centre: tuple[float, float], radius: float, size: float,
                    band: float = 0.0) -> SizeField:
        return self._add(_Feature("circle", (*centre, radius), size, band))

    def _add(self, feature: _Feature) -> SizeField:
        return SizeField(self.bulk, self.grading, (*self.features, feature))

    def __call__(self, x: float, y: float) -> float:
        size = self.bulk
        for f in self.features:
            if f.shape == "segment":
                d = _segment_distance(x, y, *f.data)
            else:
                cx, cy, radius = f.data
                d = abs(math.hypot(x - cx, y - cy) - radius)
            size = min(size, f.size + self.grading * max(d - f.band, 0.0))
        return size

    def evaluate(self, points: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
        """Target size at each row (x, y[, z]) of ``points``."""
        x, y = points[:, 0], points[:, 1]
        size = np.full(x.shape, self.bulk, dtype=np.float64)
        for f in self.features:
            if f.shape == "segment":
                ax, ay, bx, by = f.data
                dx, dy = bx - ax, by - ay
                length2 = dx * dx + dy * dy
                t = np.zeros_like(x) if length2 == 0.0 else np.clip(
                    ((x - ax) * dx + (y - ay) * dy) / length2, 0.0, 1.0)
                d = np.hypot(x - (ax + t * dx), y - (ay + t * dy))
            else:
                cx, cy, radius = f.data
                d = np.abs(np.hypot(x - cx, y - cy) - radius)
            size = np.minimum(size, f.size + self.grading * np.maximum(d - f.band, 0.0))
        return size


def _segment_distance(x: float, y: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0.0 else min(max(((x - ax) * dx + (y - ay) * dy) / length2, 0.0), 1.0)
    return math.hypot(x - (ax + t * dx), y - (ay + t * dy))
