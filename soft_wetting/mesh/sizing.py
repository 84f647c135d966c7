"""Target cell sizes: fine near features (contact line, meniscus, wall), graded to the bulk size.

The size at a point is ``min(bulk, min_f(size_f + grading * max(d_f - band_f, 0)))`` over the
features f, with d_f the exact distance to the feature. A segment's own size may grow along it
(a "ramp"): ``size_f = min(cap, size + growth * max(s - offset, 0))`` at the closest point, s its
distance from the segment's first end, so that a feature can be fine where it meets another and
coarser away from it (the meniscus away from the wall, the wall away from the contact line).
The same function drives gmsh (as its size callback, so separately meshed fluid and solid get the
same sizes), is available vectorised to check a mesh against it, and is integrated by
`soft_wetting.plan_cost` to count cells before meshing (it needs neither gmsh nor dolfinx). A
linear growth with slope ``grading`` makes neighbouring cells differ by a factor of about
``1 + grading``.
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
        interface_far: size of the meniscus band away from the wall (None: ``interface``
            everywhere). The band is at ``interface`` within ``refine_radius`` of the wall and grows
            at ``grading`` per ℓ to this size: only the contact line needs the fine cells, the rest
            of the meniscus only has to resolve ε across itself (a smaller value than
            ``interface`` makes the whole band that size).
        wall_grading: growth of the wall size per unit distance along the wall from the
            contact-line path (0: ``wall`` along the whole wall). Linear growth of the size is a
            geometric growth of the cells, the way the ridge's tails flatten away from the contact
            line; capped by ``bulk``.
        meniscus_sweep: the largest rotation (degrees) of the meniscus from the flat interface
            that its band must cover, signed: > 0 bulges towards +z (liquid advancing to +z),
            < 0 towards −z. A meniscus rotated by φ at the wall is a spherical cap whose apex
            lies R·tan(φ/2) from the contact line's cross-section: in a wide tube far outside
            a flat band. The band then covers every cap from the flat one to this one.
    """

    contact_line: float = 0.05
    interface: float = 0.05
    wall: float = 0.2
    bulk: float = 2.0
    refine_radius: float = 3.0
    interface_band: float = 0.5
    grading: float = 0.25
    travel: float = 0.0
    interface_far: float | None = None
    wall_grading: float = 0.0
    meniscus_sweep: float = 0.0

    def __post_init__(self) -> None:
        for name in ("contact_line", "interface", "wall", "bulk", "grading"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"mesh size {name} = {getattr(self, name)!r} must be > 0")
        if self.interface_far is not None and not self.interface_far > 0.0:
            raise ValueError(f"mesh size interface_far = {self.interface_far!r} must be > 0")
        for name in ("refine_radius", "interface_band", "travel", "wall_grading"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"mesh {name} = {getattr(self, name)!r} must be >= 0")
        if not abs(self.meniscus_sweep) <= 89.0:
            raise ValueError(f"mesh meniscus_sweep = {self.meniscus_sweep!r} must be within "
                             "±89 degrees")

    @classmethod
    def uniform(cls, size: float) -> MeshSizes:
        """The same size everywhere."""
        return cls(contact_line=size, interface=size, wall=size, bulk=size)


def scene_sizes(scene) -> MeshSizes:
    """A scene's `[mesh]` sizes (already in ℓ); grading keeps its default.

    The travel is a scene key, not derived from the end time, so that a run restarted with a
    later end time keeps its mesh (`soft_wetting.config.scene_warnings` says when it is short).
    """
    m = scene.mesh
    two_phase = scene.fluid.model == "two_phase"
    travel = m.refine_travel_over_ell if two_phase else 0.0
    sweep = 0.0
    if two_phase and m.meniscus_sweep_deg > 0.0:
        from soft_wetting.config.scales import derived_groups

        # the cap bulges the way the liquid is pushed: ahead (+z) of the contact line when V̄ > 0
        sweep = math.copysign(m.meniscus_sweep_deg, derived_groups(scene).speed_ratio)
    return MeshSizes(contact_line=m.contact_line_size_over_ell, interface=m.interface_size_over_ell,
                     wall=m.wall_size_over_ell, bulk=m.bulk_size_over_ell,
                     refine_radius=m.refine_radius_over_ell,
                     interface_band=m.interface_band_over_ell, travel=travel,
                     interface_far=m.interface_far_size_over_ell, wall_grading=m.wall_grading,
                     meniscus_sweep=sweep)


@dataclass(frozen=True, slots=True)
class _Feature:
    """A point, segment, circle or cap (an arc inside the tube) with its fine size and the band
    kept at that size."""

    shape: str  # "segment" (a point is a zero-length segment), "circle" or "cap"
    data: tuple[float, ...]
    size: float
    band: float
    growth: float = 0.0  # segments: the size grows along the segment from its first end ...
    offset: float = 0.0  # ... beyond this distance from it ...
    cap: float = math.inf  # ... up to this size


@dataclass(frozen=True, slots=True)
class SizeField:
    """The graded minimum over features; callable at one point, `evaluate` on many."""

    bulk: float
    grading: float
    features: tuple[_Feature, ...] = field(default_factory=tuple)

    def with_point(self, x: float, y: float, size: float, band: float) -> SizeField:
        return self._add(_Feature("segment", (x, y, x, y), size, band))

    def with_segment(self, a: tuple[float, float], b: tuple[float, float], size: float,
                     band: float = 0.0, *, growth: float = 0.0, offset: float = 0.0,
                     cap: float = math.inf) -> SizeField:
        """A segment a→b at ``size``; with ``growth`` > 0 its own size grows from ``a`` (a ramp)."""
        return self._add(_Feature("segment", (*a, *b), size, band, growth, offset, cap))

    def with_circle(self, centre: tuple[float, float], radius: float, size: float,
                    band: float = 0.0) -> SizeField:
        return self._add(_Feature("circle", (*centre, radius), size, band))

    def with_cap(self, centre_z: float, radius: float, rim: tuple[float, float], size: float,
                 band: float = 0.0) -> SizeField:
        """The arc of the circle about (0, centre_z) from the axis to the ``rim`` (r ≤ rim r).

        Only the arc inside the tube: a full circle of the meniscus's large radius would also
        refine a long sliver through the solid beyond the wall.
        """
        return self._add(_Feature("cap", (0.0, centre_z, radius, *rim), size, band))

    def _add(self, feature: _Feature) -> SizeField:
        return SizeField(self.bulk, self.grading, (*self.features, feature))

    def __call__(self, x: float, y: float) -> float:
        size = self.bulk
        for f in self.features:
            own = f.size
            if f.shape == "segment":
                d, along = _segment_distance(x, y, *f.data)
                if f.growth > 0.0:
                    own = min(f.cap, f.size + f.growth * max(along - f.offset, 0.0))
            elif f.shape == "circle":
                cx, cy, radius = f.data
                d = abs(math.hypot(x - cx, y - cy) - radius)
            else:
                d = float(_cap_distance(np.array([x]), np.array([y]), *f.data)[0])
            size = min(size, own + self.grading * max(d - f.band, 0.0))
        return size

    def evaluate(self, points: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
        """Target size at each row (x, y[, z]) of ``points``."""
        x, y = points[:, 0], points[:, 1]
        size = np.full(x.shape, self.bulk, dtype=np.float64)
        for f in self.features:
            own: float | npt.NDArray[np.float64] = f.size
            if f.shape == "segment":
                ax, ay, bx, by = f.data
                dx, dy = bx - ax, by - ay
                length2 = dx * dx + dy * dy
                t = np.zeros_like(x) if length2 == 0.0 else np.clip(
                    ((x - ax) * dx + (y - ay) * dy) / length2, 0.0, 1.0)
                d = np.hypot(x - (ax + t * dx), y - (ay + t * dy))
                if f.growth > 0.0:
                    along = t * math.sqrt(length2)
                    own = np.minimum(f.cap, f.size + f.growth * np.maximum(along - f.offset, 0.0))
            elif f.shape == "circle":
                cx, cy, radius = f.data
                d = np.abs(np.hypot(x - cx, y - cy) - radius)
            else:
                d = _cap_distance(x, y, *f.data)
            size = np.minimum(size, own + self.grading * np.maximum(d - f.band, 0.0))
        return size


def _cap_distance(x: np.ndarray, y: np.ndarray, cx: float, cy: float, radius: float,
                  rim_x: float, rim_y: float) -> np.ndarray:
    """Distance to the arc of the circle (cx, cy, radius) on the rim's side, for x ≤ rim_x.

    The nearest point of the whole circle lies on the ray from the centre; it is on the arc when
    its x is at most the rim's and it lies on the rim's side of the centre (the apex side);
    otherwise the arc's nearest point is its rim end.
    """
    rho = np.hypot(x - cx, y - cy)
    safe = np.maximum(rho, 1e-300)
    foot_x = cx + radius * (x - cx) / safe
    side = (y - cy) * (rim_y - cy) > 0.0
    on_arc = side & (foot_x <= rim_x)
    return np.where(on_arc, np.abs(rho - radius), np.hypot(x - rim_x, y - rim_y))


def _segment_distance(x: float, y: float, ax: float, ay: float, bx: float,
                      by: float) -> tuple[float, float]:
    """Distance to the segment, and the closest point's distance from its first end."""
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0.0 else min(max(((x - ax) * dx + (y - ay) * dy) / length2, 0.0), 1.0)
    return math.hypot(x - (ax + t * dx), y - (ay + t * dy)), t * math.sqrt(length2)


def tube_size_field(radius: float, length: float, meniscus_z: float,
                    sizes: MeshSizes) -> SizeField:
    """Contact line (R, z_m), meniscus z = z_m (0 ≤ r ≤ R) and wall r = R, graded to the bulk.

    With ``sizes.travel`` > 0 the contact-line refinement is the wall segment from z_m to
    z_m + travel, and the meniscus band is a row of cross-sections no more than one band width
    apart, so that the band covers every position the meniscus passes. ``interface_far`` grades
    the meniscus band away from the wall, ``wall_grading`` the wall away from the contact-line
    path (see `MeshSizes`); at their defaults the field is the ungraded one.
    """
    z_end = min(meniscus_z + sizes.travel, length)
    wall = dict(size=sizes.wall, growth=sizes.wall_grading, cap=sizes.bulk)
    field = (SizeField(sizes.bulk, sizes.grading)
             .with_segment((radius, meniscus_z), (radius, z_end), sizes.contact_line,
                           sizes.refine_radius))
    if sizes.wall_grading > 0.0:  # the wall's size grows away from the contact-line path
        field = (field.with_segment((radius, meniscus_z), (radius, 0.0), **wall)
                 .with_segment((radius, meniscus_z), (radius, z_end), sizes.wall)
                 .with_segment((radius, z_end), (radius, length), **wall))
    else:
        field = field.with_segment((radius, 0.0), (radius, length), sizes.wall)
    far = sizes.interface if sizes.interface_far is None else sizes.interface_far
    # the meniscus: from the wall (its first end) inward, fine within refine_radius of the wall
    # (a far size below the interface size makes the whole band that fine)
    meniscus = dict(size=sizes.interface, band=sizes.interface_band, growth=sizes.grading,
                    offset=sizes.refine_radius, cap=far) if far > sizes.interface else dict(
                        size=far, band=sizes.interface_band)
    band = max(sizes.interface_band, 1e-3)
    n = max(1, math.ceil((z_end - meniscus_z) / band)) if z_end > meniscus_z else 0
    for k in range(n + 1):
        z = meniscus_z + (z_end - meniscus_z) * k / max(n, 1)
        field = field.with_segment((radius, z), (0.0, z), **meniscus)
    for centre_z, cap_radius in sweep_caps(radius, meniscus_z, sizes.meniscus_sweep, band):
        field = field.with_cap(centre_z, cap_radius, (radius, meniscus_z), far,
                               sizes.interface_band)
    return field


def sweep_caps(radius: float, meniscus_z: float, sweep_deg: float,
               band: float) -> list[tuple[float, float]]:
    """(centre z_c on the axis, radius) of the caps between the flat meniscus and ``sweep_deg``.

    A cap meeting the wall r = R at z_m rotated by φ has radius R/sin φ and its apex
    s = R·tan(φ/2) from z_m. The caps are spaced evenly in s, no more than one band half-width
    apart on the axis (where they are farthest apart), so that their bands leave no gap.
    """
    if sweep_deg == 0.0:
        return []
    sign = math.copysign(1.0, sweep_deg)
    s_max = radius * math.tan(math.radians(abs(sweep_deg)) / 2.0)
    n = max(1, math.ceil(s_max / band))
    caps = []
    for k in range(1, n + 1):
        s = s_max * k / n
        phi = 2.0 * math.atan(s / radius)
        cap_radius = radius / math.sin(phi)
        caps.append((meniscus_z + sign * (s - cap_radius), cap_radius))
    return caps
