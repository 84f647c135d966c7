"""Observables of the two-phase fluid (MODEL §8): contact line, isoline and force angles, apex,
Laplace jump, spurious currents, drop/bubble area, circularity and centre of mass; the phase
change of a step; and `Observer`, the per-step row of a run (the same in the rigid-wall and the
coupled run).

Every function is collective over the solver's communicator and returns the same numbers on every
rank (P1 data along a wall or an isoline is small and gathered; integrals are reduced), so that 1
and N ranks agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import soft_wetting._petsc  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from soft_wetting.fluid import forms

if TYPE_CHECKING:
    from soft_wetting.fluid.scene import Problem


def _gather_rows(comm, rows: np.ndarray, width: int) -> np.ndarray:
    parts = comm.allgather(np.asarray(rows, dtype=float).reshape(-1, width))
    return np.concatenate(parts, axis=0) if parts else np.zeros((0, width))


def boundary_values(solver, tags, field: str = "c") -> np.ndarray:
    """(x0, x1, value) of a P1 field on the boundary facets `tags`, gathered, unique, sorted along
    the boundary's longer extent."""
    fun = solver.field(field)
    V = fun.function_space
    fdim = solver.mesh.topology.dim - 1
    facets = solver.facets(tags)
    dofs = fem.locate_dofs_topological(V, fdim, facets)
    dofs = dofs[dofs < V.dofmap.index_map.size_local]
    coords = V.tabulate_dof_coordinates()[dofs, :2]
    rows = np.column_stack([coords, fun.x.array[dofs]]) if dofs.size else np.zeros((0, 3))
    data = _gather_rows(solver.comm, rows, 3)
    if data.shape[0] == 0:
        return data
    axis = int(np.argmax(np.ptp(data[:, :2], axis=0)))
    return data[np.argsort(data[:, axis], kind="stable")]


def zero_crossings(profile: np.ndarray) -> list[tuple[float, float]]:
    """Points (x0, x1) where the sorted boundary profile (x0, x1, c) changes sign (linear in c)."""
    out = []
    c = profile[:, 2]
    for i in range(len(c) - 1):
        if c[i] == 0.0:
            out.append((profile[i, 0], profile[i, 1]))
        elif c[i] * c[i + 1] < 0.0:
            s = c[i] / (c[i] - c[i + 1])
            out.append(tuple(profile[i, :2] + s * (profile[i + 1, :2] - profile[i, :2])))
    return out


def contact_points(solver, wall_tags=None) -> list[tuple[float, float]]:
    """Where c = 0 on the wall (all crossings, in order along the wall)."""
    tags = solver.boundaries.wall if wall_tags is None else wall_tags
    return zero_crossings(boundary_values(solver, tags))


def isoline_segments(c_fun, level: float = 0.0) -> np.ndarray:
    """The level set c = level of a P1 function on triangles, as segments (n, 4) = (xa, ya, xb, yb)
    over the owned cells of this rank (not gathered)."""
    msh = c_fun.function_space.mesh
    V = c_fun.function_space
    tdim = msh.topology.dim
    n_cells = msh.topology.index_map(tdim).size_local
    cell_dofs = V.dofmap.list[:n_cells]
    coords = V.tabulate_dof_coordinates()[:, :2]
    vals = c_fun.x.array[cell_dofs] - level
    pts = coords[cell_dofs]
    segs = []
    for k in range(n_cells):
        v = vals[k]
        if v.min() > 0.0 or v.max() < 0.0:
            continue
        cross = []
        for a, b in ((0, 1), (1, 2), (2, 0)):
            if (v[a] > 0.0) != (v[b] > 0.0):
                s = v[a] / (v[a] - v[b])
                cross.append(pts[k, a] + s * (pts[k, b] - pts[k, a]))
        if len(cross) == 2:
            segs.append(np.concatenate(cross))
    return np.array(segs).reshape(-1, 4)


def level_set_moments(solver, phase: int = -1) -> tuple[float, float, float]:
    """Planar area and centroid (A, x_c, y_c) of {phase·c > 0} for the P1 field c, exact per
    triangle: no diffuse bias (∫(1 ± c)/2 over-counts a curved interface by O(ε²) and weighs the
    far field's bulk shift of c into the centroid)."""
    c_fun = solver.field("c")
    V = c_fun.function_space
    n_cells = solver.mesh.topology.index_map(solver.mesh.topology.dim).size_local
    dofs = V.dofmap.list[:n_cells]
    xy = V.tabulate_dof_coordinates()[:, :2][dofs]
    v = phase * c_fun.x.array[dofs]

    def tri_area(p):
        return 0.5 * np.abs((p[..., 1, 0] - p[..., 0, 0]) * (p[..., 2, 1] - p[..., 0, 1])
                            - (p[..., 2, 0] - p[..., 0, 0]) * (p[..., 1, 1] - p[..., 0, 1]))

    area = tri_area(xy)
    positive = v > 0.0
    count = positive.sum(axis=1)
    full = count == 3
    moments = np.array([area[full].sum(), *(area[full, None] * xy[full].mean(axis=1)).sum(axis=0)])
    for k in np.flatnonzero((count == 1) | (count == 2)):
        lone = int(np.flatnonzero(positive[k] == (count[k] == 1))[0])
        corner = [xy[k, lone]]
        for j in (j for j in range(3) if j != lone):
            t = v[k, lone] / (v[k, lone] - v[k, j])
            corner.append(xy[k, lone] + t * (xy[k, j] - xy[k, lone]))
        corner = np.array(corner)
        small = np.array([tri_area(corner), *(tri_area(corner) * corner.mean(axis=0))])
        whole = np.array([area[k], *(area[k] * xy[k].mean(axis=0))])
        moments += small if count[k] == 1 else whole - small
    total = np.empty(3)
    solver.comm.Allreduce(moments, total, op=MPI.SUM)
    return float(total[0]), float(total[1] / total[0]), float(total[2] / total[0])


def level_set_area(solver, phase: int = -1) -> float:
    """Planar area of {phase·c > 0} (see `level_set_moments`)."""
    return level_set_moments(solver, phase)[0]


def isoline_points(solver, level: float = 0.0) -> np.ndarray:
    """Midpoints of the level-set segments, gathered on every rank: (n, 2)."""
    segs = isoline_segments(solver.field("c"), level)
    mids = 0.5 * (segs[:, :2] + segs[:, 2:]) if segs.size else np.zeros((0, 2))
    return _gather_rows(solver.comm, mids, 2)


def isoline_length(solver, level: float = 0.0) -> float:
    segs = isoline_segments(solver.field("c"), level)
    local = float(np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]).sum())
    return solver.comm.allreduce(local, op=MPI.SUM)


def isoline_angle(points: np.ndarray, contact: tuple[float, float], window: tuple[float, float],
                  wall_axis: int = 0) -> float:
    """φ_iso of MODEL §8 (radians): the slope of the c = 0 isoline relative to the wall normal,
    fitted through the actual contact point over the distances δ ∈ window from the wall.

    Tube wall (normal x[0]): φ = atan[(z_int(r_cl - δ) - z_cl)/δ], positive when the interface
    leans toward +x[1] (ahead of the contact line). Least squares through the contact point.
    """
    normal = wall_axis
    tangent = 1 - wall_axis
    delta = contact[normal] - points[:, normal]
    lo, hi = window
    sel = (delta >= lo) & (delta <= hi)
    if not np.any(sel):
        return float("nan")
    dn = delta[sel]
    dt = points[sel, tangent] - contact[tangent]
    return float(math.atan(np.dot(dn, dt) / np.dot(dn, dn)))


def axis_crossing(solver) -> float:
    """The meniscus apex: x[1] where c = 0 on the axis (NaN if there is no crossing)."""
    crossings = zero_crossings(boundary_values(solver, solver.boundaries.axis))
    return float(crossings[0][1]) if crossings else float("nan")


def force_angle(solver, contact: tuple[float, float], window: float) -> float:
    """φ_F = atan2(F_z, -F_r) of the capillary force on the wall dofs within `window` of the
    contact point (radians); the meniscus pulls the wall along the interface into the fluid."""
    reaction = solver.wall_reaction(capillary_only=True)
    coords = solver.interface_coordinates()
    near = np.hypot(coords[:, 0] - contact[0], coords[:, 1] - contact[1]) <= window
    f_r = -float(reaction[0::2][near].sum())
    f_z = -float(reaction[1::2][near].sum())
    f_r = solver.comm.allreduce(f_r, op=MPI.SUM)
    f_z = solver.comm.allreduce(f_z, op=MPI.SUM)
    return float(math.atan2(f_z, -f_r))


def _integral(solver, expr) -> float:
    # UFL's estimated degree, not the step's (`solver.dx`): the integrands here are indicators
    dx = ufl.Measure("dx", domain=solver.mesh)
    form = fem.form(expr * forms.weight(solver.mesh, solver.coeffs.axisymmetric) * dx)
    return solver.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)


def phase_pressure_jump(solver, threshold: float = 0.9) -> float:
    """Mean p where c > threshold minus mean p where c < -threshold (the Laplace jump)."""
    c, _, _, p = ufl.split(solver.x)
    inside = ufl.conditional(ufl.gt(c, threshold), 1.0, 0.0)
    outside = ufl.conditional(ufl.lt(c, -threshold), 1.0, 0.0)
    return (_integral(solver, p * inside) / _integral(solver, inside)
            - _integral(solver, p * outside) / _integral(solver, outside))


def max_speed(solver, reference=None) -> float:
    """max |u - reference| over the velocity nodes (reference: a callable of x, or None)."""
    u = solver.field("u")
    vals = u.x.array.reshape(-1, 2)
    if reference is not None:
        ref = fem.Function(u.function_space)
        ref.interpolate(reference)
        vals = vals - ref.x.array.reshape(-1, 2)
    n = u.function_space.dofmap.index_map.size_local
    local = float(np.hypot(vals[:n, 0], vals[:n, 1]).max()) if n else 0.0
    return solver.comm.allreduce(local, op=MPI.MAX)


@dataclass(frozen=True)
class PhaseBody:
    """Integrals of one phase (χ = (1 ± c)/2): area (planar) or volume/2π, centre, mean velocity."""

    size: float
    centre: tuple[float, float]
    velocity: tuple[float, float]


def phase_body(solver, phase: int = -1, normalise: bool = False,
               sharp: bool = False) -> PhaseBody:
    """Area, centre of mass and mean velocity of the phase c = +1 (phase=1) or c = -1 (phase=-1).

    χ = (1 ± c)/2; with `normalise` χ is rescaled between the extreme values of c instead, which
    removes the bias of the curvature-shifted bulk values (c ≈ ±(1 + O(ε/R))) from the area. With
    `sharp` χ is the indicator of {±c > 0} (quadrature degree 8): the body as a sharp-interface
    benchmark defines it, without the diffuse wake a moving drop or bubble leaves behind.
    """
    c, _, u, _ = ufl.split(solver.x)
    if sharp:
        chi = ufl.conditional(ufl.gt(phase * c, 0.0), 1.0, 0.0)
        x = ufl.SpatialCoordinate(solver.mesh)
        dx = solver.dx(metadata={"quadrature_degree": 8})
        wr = forms.weight(solver.mesh, solver.coeffs.axisymmetric)

        def integral(expr):
            return solver.comm.allreduce(fem.assemble_scalar(fem.form(expr * wr * dx)),
                                         op=MPI.SUM)

        size = integral(chi)
        return PhaseBody(size, (integral(chi * x[0]) / size, integral(chi * x[1]) / size),
                         (integral(chi * u[0]) / size, integral(chi * u[1]) / size))
    x = ufl.SpatialCoordinate(solver.mesh)
    if normalise:
        # χ is linear in c: ∫χg from ∫cg and ∫g, so that the forms do not carry the bounds
        # (a bound written into a form is a new form to compile whenever c's extremes change)
        lo, hi = solver.c_bounds()

        def normalised(g):
            ic, i1 = _integral(solver, c * g), _integral(solver, g)
            return (ic - lo * i1 if phase > 0 else hi * i1 - ic) / (hi - lo)

        size = normalised(ufl.as_ufl(1.0))
        centre = (normalised(x[0]) / size, normalised(x[1]) / size)
        vel = (normalised(u[0]) / size, normalised(u[1]) / size)
        return PhaseBody(size, centre, vel)
    chi = 0.5 * (1.0 + phase * c)
    size = _integral(solver, chi)
    centre = (_integral(solver, chi * x[0]) / size, _integral(solver, chi * x[1]) / size)
    vel = (_integral(solver, chi * u[0]) / size, _integral(solver, chi * u[1]) / size)
    return PhaseBody(size, centre, vel)


def circularity(area: float, perimeter: float) -> float:
    """2√(πA)/P: 1 for a circle, smaller for any other shape of the same area (planar)."""
    return 2.0 * math.sqrt(math.pi * area) / perimeter if perimeter > 0 else float("nan")


def fit_circle(points: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kåsa) circle through points: (x_c, y_c, radius)."""
    x, y = points[:, 0], points[:, 1]
    A = np.column_stack([x, y, np.ones_like(x)])
    rhs = -(x**2 + y**2)
    (D, E, F), *_ = np.linalg.lstsq(A, rhs, rcond=None)
    xc, yc = -D / 2.0, -E / 2.0
    return float(xc), float(yc), float(math.sqrt(xc**2 + yc**2 - F))


def cap_radius_planar(area: float, theta_rad: float) -> float:
    """R of a planar circular cap of area A on a flat wall with angle θ: A = R²(θ - sinθ cosθ)."""
    return math.sqrt(area / (theta_rad - math.sin(theta_rad) * math.cos(theta_rad)))


@dataclass(frozen=True)
class Cap:
    """A drop on a flat wall fitted as a circular cap (planar, lengths in ℓ, angle in degrees)."""

    radius: float  # of the circle fitted to the c = 0 isoline
    angle_deg: float  # the fitted circle's angle with the wall, measured inside the drop
    area: float  # of the whole drop, χ = (c - c_min)/(c_max - c_min)
    expected_radius: float  # of the cap of that area at the prescribed angle θ

    @property
    def radius_error(self) -> float:
        return self.radius / self.expected_radius - 1.0


def planar_cap(solver) -> Cap:
    """The one definition of a drop's cap (the run's summary, the benchmark and the tests).

    The solver holds the right half of a planar drop (symmetry x[0] = 0) on the wall x[1] = 0.
    The Kåsa circle is fitted to the mirrored c = 0 isoline; the angle follows from the centre's
    height, cos θ = -y_c/R. The area normalises χ by the extreme values of c: ∫(1 + c)/2 would
    also count the curvature shift of the ambient's bulk value over the whole box, which
    over-states the area of a small drop by a few per cent.
    """
    iso = isoline_points(solver)
    _, yc, radius = fit_circle(np.vstack([iso, iso * [-1.0, 1.0]]))
    angle = math.degrees(math.acos(max(-1.0, min(1.0, -yc / radius))))
    area = 2.0 * phase_body(solver, 1, normalise=True).size
    expected = cap_radius_planar(area, math.radians(solver.coeffs.contact_angle_deg))
    return Cap(radius=radius, angle_deg=angle, area=area, expected_radius=expected)


def max_phase_change(solver) -> float:
    """max |c^{n+1} − c^n| over the mesh (global): how far the step moved the interface."""
    idx = solver.maps[0][: solver.V_c.dofmap.index_map.size_local]
    local = np.abs(solver.x.x.array[idx] - solver.x_old.x.array[idx])
    return solver.comm.allreduce(float(local.max()) if local.size else 0.0, op=MPI.MAX)


CL_SPEED_STATES = 5  # v_cl is the slope of z_cl(t) fitted over this many accepted states


def contact_line_speed(history: list[tuple[float, float]]) -> float:
    """v_cl: the least-squares slope of z_cl(t) over the (t, z_cl) pairs of `history`.

    MODEL §8 asks for dz_cl/dt "smoothed over a few steps": z_cl hops by a fraction of a cell
    as the contact line crosses wall nodes, and a one-step difference turns that into spikes
    of hop/Δt (a 0.007τ step gave 0.81 at V̄ = 0.3). A uniform motion is returned exactly.
    """
    pts = np.array([(t, z) for t, z in history if math.isfinite(z)], dtype=float)
    if len(pts) < 2 or np.ptp(pts[:, 0]) <= 0.0:
        return float("nan")
    t = pts[:, 0] - pts[:, 0].mean()
    return float(np.dot(t, pts[:, 1] - pts[:, 1].mean()) / np.dot(t, t))


class Observer:
    """The per-step observables of a set-up, as one flat dict (the metrics.csv row)."""

    def __init__(self, problem: Problem):
        self.p = problem
        self.mass0 = problem.solver.mass()
        self.size0 = None
        self.cl_history: list[tuple[float, float]] = []  # (t, z_cl) of the last few states
        self.outflow = 0.0  # ∫ boundary flux dt of the accepted steps
        # X_f of a translating frame (the coupled run sets it): mesh ζ = lab z − X_f; z_cl and
        # v_cl are reported in the lab, the angles are measured in the mesh
        self.frame_position = 0.0

    def state(self) -> dict:
        """What the observables carry from step to step (checkpointed)."""
        t, z = zip(*self.cl_history, strict=True) if self.cl_history else ((), ())
        return {"mass0": self.mass0, "outflow": self.outflow,
                "cl_t": np.asarray(t, dtype=float), "cl_z": np.asarray(z, dtype=float)}

    def restore(self, state: dict) -> None:
        self.mass0, self.outflow = state["mass0"], state["outflow"]
        self.cl_history = [(float(t), float(z))
                           for t, z in zip(state["cl_t"], state["cl_z"], strict=True)]

    def accepted(self) -> None:
        """Book the step's boundary flux (call between solve and advance)."""
        self.outflow += self.p.solver.outflow_increment()

    def row(self) -> dict:
        s = self.p.solver
        case = self.p.case
        eps = self.p.coeffs.width
        lo, hi = s.c_bounds()
        row = {"t": s.t, "dt": float(s.dt.value), "iterations": s.report.iterations,
               "residual0": s.report.residual_norm0,  # at the accepted state (both modes)
               "residual": s.report.residual_norm,  # after Newton (NaN: linearised, not formed)
               "c_min": lo, "c_max": hi,
               "mass": s.mass(), "max_speed": max_speed(s)}
        if case.setup == "meniscus":
            inflow = self.p.solver.inflow_speed * (2.0 if s.coeffs.axisymmetric else 1.5)
            # ∫c changes only by what the ends let through: the drift is the balance's residual
            row["mass_drift"] = row["mass"] - self.mass0 + self.outflow
            pts = contact_points(s)
            z_cl = pts[0][1] if pts else float("nan")
            r_cl = pts[0][0] if pts else float("nan")
            row["z_cl"] = z_cl + self.frame_position
            if not self.cl_history or s.t > self.cl_history[-1][0]:
                self.cl_history = [*self.cl_history,
                                   (s.t, row["z_cl"])][-CL_SPEED_STATES:]
            row["v_cl"] = contact_line_speed(self.cl_history)
            row["apex"] = axis_crossing(s)
            iso = isoline_points(s)
            window = tuple(w * eps for w in case.isoline_window_over_eps)
            row["phi_iso_deg"] = math.degrees(isoline_angle(iso, (r_cl, z_cl), window))
            row["phi_force_deg"] = math.degrees(
                force_angle(s, (r_cl, z_cl), case.force_window_over_eps * eps))
            shift = s.frame_velocity
            row["max_speed_minus_poiseuille"] = max_speed(
                s, lambda x: np.vstack([0.0 * x[0],
                                        inflow * (1.0 - (x[0] / self.p.radius) ** 2) - shift]))
        else:
            row["mass_drift"] = row["mass"] - self.mass0
            phase = 1 if case.setup == "drop" else -1
            body = phase_body(s, phase)
            row["phase_size"] = body.size  # ∫(1 ± c)/2: conserved exactly
            row["centre_x"], row["centre_y"] = body.centre
            row["rise_velocity"] = body.velocity[1]
            if case.setup == "bubble":
                # Hysing et al. define centre and rise velocity over the bubble {c < 0}; the
                # diffuse χ also weighs the wake the bubble leaves behind (kept as *_diffuse)
                sharp = phase_body(s, phase, sharp=True)
                row["centre_y_diffuse"], row["rise_velocity_diffuse"] = (row["centre_y"],
                                                                         row["rise_velocity"])
                row["centre_x"], row["centre_y"] = sharp.centre
                row["rise_velocity"] = sharp.velocity[1]
                # half domain (symmetry x[0] = 0): the whole bubble has twice area and perimeter
                area = level_set_area(s, phase)
                row["circularity"] = circularity(2.0 * area, 2.0 * isoline_length(s))
            else:
                pts = contact_points(s)
                row["contact_x"] = pts[-1][0] if pts else float("nan")
                cap = planar_cap(s)  # the benchmark's and the tests' definition
                row["cap_radius"] = cap.radius
                row["cap_angle_deg"] = cap.angle_deg
                row["cap_radius_expected"] = cap.expected_radius
                row["cap_radius_error"] = cap.radius_error
        return {k: (float(v) if not isinstance(v, int) else v) for k, v in row.items()}


# Hysing et al. (IJNMF 60, 2009), case 1: the reference of VALIDATION.md rung 6 (TP2D's values;
# y_c at t = 3)
HYSING_CASE1 = {"max_rise_velocity": 0.2417, "t_max_rise": 0.92, "min_circularity": 0.9013,
                "t_min_circularity": 1.9, "centre_y_end": 1.082}
HYSING_CASE1_END_TIME = 3.0


def is_hysing_case1(problem: Problem) -> bool:
    """Whether a bubble problem is Hysing's case 1 in the scaled numbers the shipped scene uses
    (ρ 1000/100, μ 10/1, σ 24.5, g 0.98, box 0.5 × 2 (half domain), r0 0.25 at 0.5)."""
    k = problem.coeffs
    if problem.case.setup != "bubble" or k.axisymmetric:
        return False
    given = (k.density_liquid, k.density_ambient, k.viscosity_liquid, k.viscosity_ambient,
             k.surface_tension, k.gravity, problem.radius, problem.length, problem.body_radius,
             problem.body_centre)
    wanted = (1000.0, 100.0, 10.0, 1.0, 24.5, 0.98, 0.5, 2.0, 0.25, 0.5)
    return all(math.isclose(a, b, rel_tol=1e-9) for a, b in zip(given, wanted, strict=True))


class BubbleRecord:
    """The benchmark numbers of a rising bubble over the accepted states of a run: the largest
    rise velocity and the smallest circularity with their times, and the latest centre height
    (checkpointed with the run, so a restarted run reports the same numbers)."""

    def __init__(self):
        self.values = {"max_rise_velocity": -math.inf, "t_max_rise": math.nan,
                       "min_circularity": math.inf, "t_min_circularity": math.nan,
                       "centre_y_end": math.nan, "t_end": math.nan}

    def add(self, row: dict) -> None:
        v = self.values
        if row["rise_velocity"] > v["max_rise_velocity"]:
            v["max_rise_velocity"], v["t_max_rise"] = row["rise_velocity"], row["t"]
        if row["circularity"] < v["min_circularity"]:
            v["min_circularity"], v["t_min_circularity"] = row["circularity"], row["t"]
        v["centre_y_end"], v["t_end"] = row["centre_y"], row["t"]

    def state(self) -> dict:
        return dict(self.values)

    def restore(self, state: dict) -> None:
        self.values.update({k: float(x) for k, x in state.items() if k in self.values})

    def against_hysing(self) -> dict:
        """The record with the case-1 reference and the relative error of each number; y_c only
        when the run ended at the reference's t = 3."""
        out = {"values": dict(self.values), "reference": dict(HYSING_CASE1), "error": {}}
        for key in ("max_rise_velocity", "min_circularity", "centre_y_end"):
            if key == "centre_y_end" and not math.isclose(self.values["t_end"],
                                                          HYSING_CASE1_END_TIME, abs_tol=1e-9):
                continue
            out["error"][key] = self.values[key] / HYSING_CASE1[key] - 1.0
        return out
