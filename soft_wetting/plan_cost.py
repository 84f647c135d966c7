"""What a run will need, before it starts: cells, dofs, memory and time per step (a-priori).

Nothing here loads gmsh or dolfinx, so `validate` can print it in a second.

- **Cells.** gmsh meshes to the size field h(x) of `soft_wetting.mesh.sizing`; a triangle of edge
  h covers √3/4·h², so a region holds ≈ κ ∫ 4/(√3 h²) dA cells. The integral is taken by an
  adaptive quadtree (boxes split until 1/h² varies by < 50 % over a box or the box is smaller than
  a quarter of the smallest size in it); κ (`GMSH_CELL_FACTOR`) is gmsh's own packing, measured on
  the meshes of `docs/paper_scene.md`.
- **Dofs.** A triangulation with T cells and B boundary edges has E = (3T + B)/2 edges and
  V = E − T + 1 vertices (one hole-free region; B ≈ ∮ ds/h). The fluid's P1 c, P1 μ, P2 vector u,
  P1 p have 5V + 2E dofs; the solid's n P2 vectors + P1 pressure (2n + 1)V + 2nE: n = 1 (d) in
  the lab frame, n = 2 (d and its material rate ḋ) on the translating annulus.
- **Memory and time.** Memory linear in the fluid dofs N_f, time a power of N_f (the fluid's LU
  factorisation each step dominates both), fitted to coupled runs on this machine (2 ranks,
  `docs/paper_scene.md`, which also states the error on cases the fit did not see). The time has
  one law per frame: a lab step re-couples a meniscus that crosses wall material every step
  (several coupling iterations), a settled translating step converges in one. A translating
  solid that reuses its factors scales the translating law by a measured ratio. Other rank
  counts scale the 2-rank law by the measured speed-up (`speed_up`): small points hardly gain.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from soft_wetting.mesh.sizing import SizeField, scene_sizes, tube_size_field

# gmsh's Frontal-Delaunay cells per "ideal" cell of ∫ 4/(√3 h²) dA (docs/paper_scene.md)
GMSH_CELL_FACTOR = 1.05
# Peak resident memory summed over the ranks of a coupled run ≈ MEM_PER_RANK·ranks +
# MEM_PER_DOF·N_f bytes; wall seconds per coupled step on 2 ranks ≈ STEP_COEF·N_f^STEP_EXP
# (least squares on 4 runs of 11 k–245 k fluid dofs, checked on two of ≈ 1 M; docs/paper_scene.md
# "Cost model"; other rank counts by the measured speed-up, `SPEED_UP_2_RANKS`).
MEM_PER_RANK = 0.24e9
MEM_PER_DOF = 6.65e3
STEP_COEF = 5.6e-4
STEP_EXP = 0.88
# the translating frame (fresh factorisation, 2 ranks, a quiet machine): the long-run tube's 30τ
# (41.8 k fluid dofs, 0.97 s per step) and the paper point (241.6 k, 6.7 s per step); two points,
# so the law is their power line (docs/paper_scene.md "Cost model")
STEP_COEF_TRANSLATING = 0.97 / 41_783.0**1.10
STEP_EXP_TRANSLATING = 1.10
# with `solver.solid_factorisation = "reuse"` the translating step costs this fraction of the
# fresh one: 1.64 against 2.54 s per step, the two runs of benchmarks/factorisation_reuse.py on
# paper_channel.toml (docs/solid.md "Reusing the solid's factorisation")
SOLID_REUSE_STEP_FACTOR = 0.65
# the finite-strain wall (`solid.kinematics = "finite"`: Newton, a fresh LU per iteration) against
# the linear wall with fresh factors, per coupled step: the lab frame's V̄ = 0.1 tube, 1075 s
# against 321 s for the same 600 steps (docs/solid.md "The coupled V̄ = 0.1 run with both
# walls"); the translating frame's stick-slip demo, 0.493 against 0.168 s per step (docs/solid.md
# "The stick-slip point with both walls")
FINITE_STEP_FACTOR = {"lab": 3.35, "translating": 2.9}
CALIBRATED_RANKS = 2
# Measured speed-up of a coupled step on 2 ranks against 1, by fluid dofs: the median later step
# of `benchmarks/ranks_breakdown.py` on the quiet machine (the demo tube, the matched α_s = 0.05
# tube, the 10ℓ channel at dt 0.05τ; the paper point at 0.005τ). Small points hardly scale:
# the solid solve does not, and the fluid's LU has little to share.
SPEED_UP_2_RANKS = ((11_094, 1.10), (68_044, 1.30), (108_017, 1.53), (662_247, 1.75))
# Only this fraction of the machine's memory is planned for: the OS and other users need the rest,
# and the memory model is good to about ±6 % (docs/paper_scene.md).
MEMORY_HEADROOM = 0.8


@dataclass(frozen=True, slots=True)
class Region:
    """Cells, boundary edges and dofs of one meshed region (fluid or solid)."""

    cells: float
    boundary_edges: float

    @property
    def edges(self) -> float:
        return (3.0 * self.cells + self.boundary_edges) / 2.0

    @property
    def vertices(self) -> float:
        return self.edges - self.cells + 1.0


@dataclass(frozen=True, slots=True)
class CostEstimate:
    fluid: Region | None
    solid: Region | None
    memory_bytes: float
    seconds_per_step: float
    ranks: int
    solid_vectors: int = 1  # P2 vector fields of the solid: d, and ḋ on the translating annulus

    @property
    def fluid_dofs(self) -> float:
        return 0.0 if self.fluid is None else 5.0 * self.fluid.vertices + 2.0 * self.fluid.edges

    @property
    def solid_dofs(self) -> float:
        if self.solid is None:
            return 0.0
        n = self.solid_vectors
        return (2.0 * n + 1.0) * self.solid.vertices + 2.0 * n * self.solid.edges


def ideal_cells(field: SizeField, x0: float, x1: float, y0: float, y1: float,
                tol: float = 0.5) -> float:
    """∫ 4/(√3 h²) over the box [x0, x1] × [y0, y1]: the equilateral cells of the size field."""
    h_min = min([f.size for f in field.features] + [field.bulk])
    # start from boxes small enough that their samples (corners, centre) see every feature's
    # graded zone, which reaches (bulk - size)/grading from it (a zone narrower than 5 h_min
    # changes the count little)
    start = max(0.5 * (field.bulk - h_min) / field.grading, 10.0 * h_min)
    nx, ny = (max(1, math.ceil((b - a) / start)) for a, b in ((x0, x1), (y0, y1)))
    xs, ys = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
    gx, gy = np.meshgrid(xs[:-1], ys[:-1], indexing="ij")
    boxes = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, (x1 - x0) / nx),
                             np.full(gx.size, (y1 - y0) / ny)])
    total = 0.0
    for _ in range(40):
        if boxes.size == 0:
            break
        x, y, w, h = boxes.T
        pts = np.concatenate([np.column_stack([x + a * w, y + b * h])
                              for a, b in ((0, 0), (1, 0), (0, 1), (1, 1), (0.5, 0.5))])
        size = field.evaluate(pts).reshape(5, -1)
        f = 1.0 / size**2
        done = (f.max(axis=0) < (1.0 + tol) * f.min(axis=0)) | (
            np.maximum(w, h) < 0.25 * size.min(axis=0))
        mean = (f[:4].mean(axis=0) + 2.0 * f[4]) / 3.0
        total += float(np.sum((w * h * mean)[done]))
        rest = boxes[~done]
        x, y, w, h = rest.T / np.array([1.0, 1.0, 2.0, 2.0])[:, None]
        boxes = np.concatenate([np.column_stack([x + a * w, y + b * h, w, h])
                                for a, b in ((0, 0), (1, 0), (0, 1), (1, 1))])
    return total * 4.0 / math.sqrt(3.0)


def boundary_edges(field: SizeField, corners: list[tuple[float, float]]) -> float:
    """∮ ds/h around the polygon ``corners``: the boundary edges gmsh puts on it."""
    h_min = min([f.size for f in field.features] + [field.bulk])
    total = 0.0
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
        length = math.hypot(bx - ax, by - ay)
        n = max(2, math.ceil(4.0 * length / h_min))
        t = (np.arange(n) + 0.5) / n
        pts = np.column_stack([ax + t * (bx - ax), ay + t * (by - ay)])
        total += float(np.sum(1.0 / field.evaluate(pts))) * length / n
    return total


def _region(field: SizeField, x0: float, x1: float, y0: float, y1: float) -> Region:
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return Region(cells=GMSH_CELL_FACTOR * ideal_cells(field, x0, x1, y0, y1),
                  boundary_edges=boundary_edges(field, corners))


def estimate(scene, ranks: int = CALIBRATED_RANKS) -> CostEstimate | None:
    """The a-priori cost of a tube scene meshed by gmsh (None for solid-only or file meshes)."""
    from soft_wetting.config.scales import derived_groups

    if scene.fluid.model == "none" or scene.mesh.file:
        return None
    g = derived_groups(scene)
    R, h_s, L = g.radius_over_ell, g.thickness_over_ell, g.length_over_ell
    field = tube_size_field(R, L, scene.geometry.meniscus_position * L, scene_sizes(scene))
    fluid = _region(field, 0.0, R, 0.0, L)
    solid = None if scene.solid.model == "rigid" else _region(field, R, R + h_s, 0.0, L)
    n_f = 5.0 * fluid.vertices + 2.0 * fluid.edges
    memory = MEM_PER_RANK * ranks + MEM_PER_DOF * n_f
    translating = scene.frame.kind == "translating"
    coef, exp = ((STEP_COEF_TRANSLATING, STEP_EXP_TRANSLATING) if translating
                 else (STEP_COEF, STEP_EXP))
    seconds = coef * n_f**exp * speed_up(n_f, CALIBRATED_RANKS) / speed_up(n_f, ranks)
    if scene.solid.kinematics == "finite":  # (which factorises afresh: the loader checks)
        seconds *= FINITE_STEP_FACTOR[scene.frame.kind]
    elif translating and scene.solver.solid_factorisation == "reuse":
        seconds *= SOLID_REUSE_STEP_FACTOR
    return CostEstimate(fluid=fluid, solid=solid, memory_bytes=memory, seconds_per_step=seconds,
                        ranks=ranks, solid_vectors=2 if translating else 1)


def speed_up(fluid_dofs: float, ranks: int) -> float:
    """A coupled step's speed-up on `ranks` ranks against 1: `SPEED_UP_2_RANKS` interpolated in
    log dofs (held at its ends) for 2; beyond 2 ranks ideal from there (not measured)."""
    if ranks <= 1:
        return 1.0
    dofs, gains = zip(*SPEED_UP_2_RANKS, strict=True)
    two = float(np.interp(math.log(max(fluid_dofs, 1.0)), np.log(dofs), gains))
    return two * ranks / 2.0


@dataclass(frozen=True, slots=True)
class Machine:
    memory_bytes: float  # total physical memory
    cores: int


def this_machine() -> Machine:
    """Physical memory (os.sysconf, else /proc/meminfo) and cores (os.cpu_count)."""
    try:
        memory = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        memory = math.nan
        try:
            with open("/proc/meminfo") as fh:
                for line in fh:
                    if line.startswith("MemTotal:"):
                        memory = float(line.split()[1]) * 1024.0
        except OSError:
            pass
    return Machine(memory_bytes=memory, cores=os.cpu_count() or 1)


def describe(est: CostEstimate, machine: Machine) -> list[str]:
    """The lines `validate` prints under "cost (a-priori)"."""
    lines = []
    if est.fluid is not None:
        lines.append(f"fluid         : ≈ {est.fluid.cells:,.0f} cells, {est.fluid_dofs:,.0f} dofs "
                     "(P1 c, P1 μ, P2 u, P1 p)")
    if est.solid is not None:
        fields = "P2 d, P2 ḋ, P1 p" if est.solid_vectors == 2 else "P2 d, P1 p"
        lines.append(f"solid         : ≈ {est.solid.cells:,.0f} cells, {est.solid_dofs:,.0f} dofs "
                     f"({fields})")
    lines.append(f"memory        : ≈ {est.memory_bytes / 1e9:.2g} GB on {est.ranks} ranks "
                 f"(this machine: {machine.memory_bytes / 1e9:.3g} GB, {machine.cores} cores)")
    lines.append(f"time per step : ≈ {est.seconds_per_step:.2g} s on {est.ranks} ranks "
                 "(a coupled step, fitted to runs on this machine: read it as ±2×)")
    return lines


def cost_warnings(est: CostEstimate, machine: Machine) -> list[str]:
    """A run that will not fit this machine's memory, or wants more ranks than it has cores."""
    out = []
    budget = MEMORY_HEADROOM * machine.memory_bytes
    if est.memory_bytes > budget:
        out.append(f"the run needs ≈ {est.memory_bytes / 1e9:.3g} GB but this machine has "
                   f"{machine.memory_bytes / 1e9:.3g} GB ({MEMORY_HEADROOM:.0%} of it is planned "
                   f"for): ≈ {est.fluid_dofs:,.0f} fluid dofs; coarsen mesh.* (e.g. "
                   "mesh.interface_far_size_over_ell, mesh.refine_travel_over_ell) or shorten "
                   "the tube")
    if est.ranks > machine.cores:
        out.append(f"the estimate is for {est.ranks} ranks but this machine has "
                   f"{machine.cores} cores")
    return out


# MODEL "Frame choice": clamp the solid at least ~4 h_s from the meniscus on both sides (the
# ridge's tails, H(±100ℓ) ≈ −0.004ℓ at h_s = 26ℓ), plus the wake behind it, which relaxes as
# exp(−x/(V̄τ)): 3 V̄τ leave 5 % of it at the clamp.
CLAMP_OVER_THICKNESS = 4.0
WAKE_OVER_SPEED_TAU = 3.0


@dataclass(frozen=True, slots=True)
class DomainCheck:
    """Distances (ℓ) from the meniscus to the clamped solid ends, against what they must be.

    ``travel`` is how far the meniscus moves through the mesh: V̄·end_time in the lab frame, 0 in
    the translating frame; ``wake`` is the relaxing solid behind it, V̄·min(end_time, 3τ) in
    either frame (in the lab frame it lies on the path travelled). Behind it the end must clear
    the clamp distance at the start and the clamp distance plus the wake at the end; ahead of it
    the clamp distance at the end.
    """

    frame: str
    length: float
    meniscus_z: float
    travel: float
    clamp: float
    wake: float
    ell: float  # m

    @property
    def behind(self) -> float:
        return min(self.meniscus_z, self.meniscus_z + self.travel - self.wake)

    @property
    def ahead(self) -> float:
        return self.length - self.meniscus_z - self.travel

    def length_needed(self) -> float:
        """The shortest tube (ℓ) at the scene's meniscus_position that passes."""
        p = self.meniscus_z / self.length
        return max((self.travel + self.clamp) / (1.0 - p), self.clamp / p,
                   (self.clamp + max(self.wake - self.travel, 0.0)) / p)


def domain_check(scene) -> DomainCheck | None:
    """For a fluid-loaded deformable wall with a meniscus (None otherwise)."""
    from soft_wetting.config.scales import derived_groups

    if (scene.fluid.model != "two_phase" or scene.solid.model == "rigid"
            or scene.forcing.load != "fluid"):
        return None
    g = derived_groups(scene)
    frame = scene.frame.kind
    speed, end = abs(g.speed_ratio), scene.time.end_time_over_tau
    return DomainCheck(frame=frame, length=g.length_over_ell,
                       meniscus_z=scene.geometry.meniscus_position * g.length_over_ell,
                       travel=speed * end if frame == "lab" else 0.0,
                       clamp=CLAMP_OVER_THICKNESS * g.thickness_over_ell,
                       wake=speed * min(end, WAKE_OVER_SPEED_TAU), ell=g.ell)


def describe_domain(dc: DomainCheck) -> list[str]:
    return [f"domain        : {dc.frame} frame; solid clamped {dc.behind:.4g} ℓ behind and "
            f"{dc.ahead:.4g} ℓ ahead of the meniscus over the run (travel {dc.travel:.3g} ℓ); "
            f"needs ≥ {dc.clamp:.4g} ℓ (4 h_s) on both sides + the wake {dc.wake:.3g} ℓ "
            "(V̄·min(end_time, 3τ)) behind"]


def domain_warnings(dc: DomainCheck | None) -> list[str]:
    if dc is None:
        return []
    short = []
    if dc.ahead < dc.clamp:
        short.append(f"the clamped solid end ahead of the meniscus is {dc.ahead:.4g} ℓ away at "
                     f"the end of the run ({dc.frame} frame, travel {dc.travel:.3g} ℓ), below "
                     f"4 h_s = {dc.clamp:.4g} ℓ")
    if dc.behind < dc.clamp:
        short.append(f"the clamped solid end behind the meniscus is {dc.behind:.4g} ℓ from it "
                     f"(the wake of {dc.wake:.3g} ℓ excluded), below 4 h_s = "
                     f"{dc.clamp:.4g} ℓ")
    need = dc.length_needed()
    return [f"{s}: set geometry.length ≥ {_round_up(need * dc.ell):.3g} m (= {need:.4g} ℓ at "
            f"geometry.meniscus_position = {dc.meniscus_z / dc.length:.3g}), or move "
            "geometry.meniscus_position" for s in short]


@dataclass(frozen=True, slots=True)
class MeniscusBulge:
    """How far (ℓ) the meniscus's apex runs from the contact line's cross-section, against the
    distance its refined band covers there.

    A meniscus rotated by φ at the wall is a spherical cap with its apex R·tan(φ/2) from the
    contact line: 8.7ℓ at φ = 15° in the paper point's R = 66ℓ, far beyond a flat band of
    ±0.5ℓ. The expected φ is the model's interface rotation φ_w at V̄, or its maximum over V
    at speeds beyond the maximum's (a stick-slip cycle reaches about the maximum, the paper's
    Fig. 4). The band covers its half-width, and beyond it: in the translating frame the caps
    up to `mesh.meniscus_sweep_deg`; in the lab frame the refined path that the run will not
    have used up by its end (the caps are drawn at the initial meniscus only).
    """

    frame: str
    rotation_deg: float
    apex: float
    covered: float
    travel: float  # lab frame: V̄·end_time


def meniscus_bulge(scene) -> MeniscusBulge | None:
    """For a moving meniscus on a wall with the plane-strain model (None otherwise)."""
    from soft_wetting.analytic.ridge import RidgeParameters, interface_rotation, maximum_rotation
    from soft_wetting.config.scales import derived_groups

    g = derived_groups(scene)
    speed = abs(g.speed_ratio)
    # the cap's apex is R·tan(φ/2) ahead in a tube and in a planar channel of half-width R alike
    if (scene.fluid.model != "two_phase" or scene.solid.model == "rigid" or speed == 0.0
            or not g.alpha_s > 0.0):
        return None
    v_max, phi_max = maximum_rotation(RidgeParameters(alpha_s=g.alpha_s,
                                                      eps_over_ell=g.eps_over_ell,
                                                      gamma_ratio=g.gamma_ratio), "interface")
    phi = phi_max if speed >= v_max else float(interface_rotation(
        speed, g.alpha_s, g.eps_over_ell, g.gamma_ratio))
    m, R, frame = scene.mesh, g.radius_over_ell, scene.frame.kind
    travel = speed * scene.time.end_time_over_tau if frame == "lab" else 0.0
    if frame == "lab":
        covered = m.interface_band_over_ell + max(m.refine_travel_over_ell - travel, 0.0)
    else:
        covered = m.interface_band_over_ell + R * math.tan(
            math.radians(m.meniscus_sweep_deg) / 2.0)
    return MeniscusBulge(frame=frame, rotation_deg=math.degrees(phi),
                         apex=R * math.tan(phi / 2.0), covered=covered, travel=travel)


def bulge_warnings(bulge: MeniscusBulge | None) -> list[str]:
    if bulge is None or bulge.apex <= bulge.covered:
        return []
    if bulge.frame == "lab":
        fix = (f"set mesh.refine_travel_over_ell ≥ {bulge.travel + bulge.apex:.3g} (the path "
               "V̄·end_time plus the bulge)")
    else:
        fix = f"set mesh.meniscus_sweep_deg ≥ {math.ceil(bulge.rotation_deg)}"
    return [f"the meniscus is expected to bulge {bulge.apex:.3g} ℓ ahead of the contact line "
            f"(a cap rotated by φ_w ≈ {bulge.rotation_deg:.3g}° of the model), but its refined "
            f"band covers {bulge.covered:.3g} ℓ there ({bulge.frame} frame): the interface "
            f"would leave its fine cells for bulk ones; {fix} (docs/paper_scene.md, "
            "\"The meniscus bulges\")"]


def _round_up(x: float, digits: int = 3) -> float:
    """``x`` rounded up to ``digits`` significant digits (a printed bound that still holds)."""
    scale = 10.0 ** (math.floor(math.log10(abs(x))) - digits + 1)
    return math.ceil(x / scale) * scale
