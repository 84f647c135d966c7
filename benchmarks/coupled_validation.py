"""VALIDATION "Coupled soft wetting" rung 1: steady braking at V̄ = 0.1 and 0.3 against MODEL §5.4.

Sub-commands (each has --help):

    .venv/bin/python benchmarks/coupled_validation.py run --speed 0.3 [--end 6 --wall 1200]
    .venv/bin/python benchmarks/coupled_validation.py analyse [--plot PATTERN ...]
    .venv/bin/python benchmarks/coupled_validation.py state|continue|freeze RUN   # probes of a run
    .venv/bin/python benchmarks/coupled_validation.py solid RUN ...   # the solid alone, ideal load

`run` drives one coupled run (`soft_wetting.run.run_scene`) into
``results/coupled_validation/`` (untracked: fields and checkpoints are large). `analyse` reads
every run there, averages the observables over the last `--window` τ of each run (the "steady"
part, with its spread), compares them with the plane-strain model at the run's own α_s and ε/ℓ
(φ_iso and φ_F with φ_w, the ridge-tip slope with −H'(0), MODEL §5.4, §8; both at the measured
mean contact-line speed and at the imposed V̄), prints a table, writes
``benchmarks/results/coupled_validation.csv`` and draws ``docs/figures/coupled_validation_*.png``.

The geometry approaches the plane-strain model (R ≫ h_s) as far as two shared cores allow:
R = 15ℓ, h_s = 5ℓ (α_s = h_s ... see `derived_groups`), L = 30ℓ with the meniscus in the middle,
so it stays ≥ 2 h_s from both ends; 0.1ℓ cells within 3ℓ of the initial contact line.
"""

from __future__ import annotations

import argparse
import csv
import fnmatch
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "results" / "coupled_validation"
CSV_OUT = ROOT / "benchmarks" / "results" / "coupled_validation.csv"
FIGURES = ROOT / "docs" / "figures"
ELL = 38e-6  # ℓ = γ_s/G0 of the paper's materials (the scene file's SI values)


def scene_overrides(speed: float, end: float, wall: float, radius: float, thickness: float,
                    length: float, h_cl: float, dt: float, fields_every: int = 0) -> list[str]:
    """The validation scene: the paper's materials (the defaults) in a wide, long tube."""
    return [
        f'name="validation_v{speed:g}"', f'output.run_id="v{speed:g}_R{radius:g}_h{h_cl:g}"',
        f"geometry.radius={radius * ELL!r}", f"geometry.wall_thickness={thickness * ELL!r}",
        f"geometry.length={length * ELL!r}", f"forcing.speed_ratio={speed!r}",
        f"mesh.contact_line_size_over_ell={h_cl!r}", f"mesh.interface_size_over_ell={h_cl!r}",
        "mesh.wall_size_over_ell=0.3", "mesh.bulk_size_over_ell=2.0",
        "mesh.refine_radius_over_ell=3.0",
        f"time.end_time_over_tau={end!r}", f"time.dt_over_tau={dt!r}",
        f"time.dt_max_over_tau={dt!r}", "time.adaptive=false",
        f"time.wall_time_limit={wall!r}",
        f"output.fields_every={fields_every}", "output.checkpoint_every=20",
        "output.figures=true",
    ]


def widen_meniscus_band(half_width: float) -> None:
    """Keep the meniscus-size band ±half_width (ℓ) around the initial meniscus, not ±0.5ℓ.

    Work-around, not a fix: `soft_wetting.mesh.scene.sizes_from_scene` leaves
    `MeshSizes.interface_band` at its default 0.5ℓ (the scene has no key for it), so a meniscus
    that travels more than ~1ℓ leaves the refined band; at cells of 2.5–3ε the phase field
    overshot (c_min = −4.7) and the run stopped with a crushed fluid cell (V̄ = 0.3, R = 15ℓ,
    t = 5.65τ, travel 1.8ℓ). Patched here for the validation runs only.
    """
    import dataclasses

    import soft_wetting.mesh.scene as mesh_scene

    original = mesh_scene.sizes_from_scene

    def sizes(scene):
        return dataclasses.replace(original(scene), interface_band=half_width)

    mesh_scene.sizes_from_scene = sizes


def material_frame(system) -> dict[str, float]:
    """Ridge observables at the material point under the contact line.

    `CoupledSoftWetting.observables` evaluates the ridge slope at s = z_cl and the lag as
    z_top − z_cl. But H(s) is indexed by the wall's *reference* coordinate s, while z_cl is the
    contact line's *current* position. The wall also moves tangentially (d_z ≈ +0.02–0.04ℓ at the
    contact line on the tiny tube at V̄ = 0.3, growing with the ridge), so the material point
    under the contact line is s_cl = z_cl − d_z(s_cl). In the linear model the traction centre
    is that material point. Here: s_cl by fixed-point iteration, −H'(s_cl), and the ridge lag
    s_top − s_cl.
    """
    from soft_wetting.solid.observables import ridge_maximum, slope_at

    obs = system.observer.row()
    z_cl = obs.get("z_cl", math.nan)
    solid = system.solid
    surface = solid.surface
    H = surface.values(solid.d_n)
    tangential = 1 - surface.normal_component
    local = solid.d_n.x.array[surface.blocks * surface.bs + tangential]
    d_t = np.concatenate(surface.comm.allgather(local))[surface.order]
    if not (math.isfinite(z_cl) and surface.s[0] < z_cl < surface.s[-1]):
        return {"wall_dz_at_cl_over_ell": math.nan, "phi_ridge_tip_material_deg": math.nan,
                "ridge_lag_material_over_ell": math.nan}
    s_cl = z_cl
    for _ in range(20):
        s_cl = z_cl - float(np.interp(s_cl, surface.s, d_t))
    s_top, _ = ridge_maximum(surface.s, H)
    return {"wall_dz_at_cl_over_ell": z_cl - s_cl,
            "phi_ridge_tip_material_deg": math.degrees(-slope_at(surface.s, H, s_cl)),
            "ridge_lag_material_over_ell": s_top - s_cl}


def add_material_frame_observables() -> None:
    """Append `material_frame` to every metrics row of the coupled run (script-side patch)."""
    from soft_wetting.coupling.system import CoupledSoftWetting

    original = CoupledSoftWetting.observables

    def observables(self):
        return {**original(self), **material_frame(self)}

    CoupledSoftWetting.observables = observables


def cmd_run(args: argparse.Namespace) -> None:
    import logging

    from mpi4py import MPI

    from soft_wetting.config import load_scene
    from soft_wetting.run import run_scene

    # one log under mpiexec: the other ranks report warnings only
    logging.basicConfig(level=logging.INFO if MPI.COMM_WORLD.rank == 0 else logging.WARNING,
                        format="%(asctime)s %(message)s")
    overrides = scene_overrides(args.speed, args.end, args.wall, args.radius, args.thickness,
                                args.length, args.h_cl, args.dt, args.fields_every)
    if args.band is not None:
        widen_meniscus_band(args.band)
        overrides += [f"mesh.interface_size_over_ell={args.interface_size!r}",
                      f'output.run_id="v{args.speed:g}_R{args.radius:g}_h{args.h_cl:g}'
                      f'_band{args.band:g}{args.suffix}"']
    elif args.suffix:
        overrides.append(f'output.run_id="v{args.speed:g}_R{args.radius:g}_h{args.h_cl:g}'
                         f'{args.suffix}"')
    scene = load_scene(overrides=overrides + args.extra)
    metrics = RUNS / scene.output.run_id / "metrics.csv"
    if not (args.restart and metrics.exists()
            and "wall_dz_at_cl_over_ell" not in metrics.read_text().split("\n", 1)[0]):
        add_material_frame_observables()  # a restart keeps the columns of the file it continues
    summary = run_scene(scene, out=RUNS, restart=args.restart)
    print(json.dumps({k: summary[k] for k in ("status", "steps", "t_over_tau", "fluid_dofs",
                                              "solid_dofs", "loop_wall_time_s")}, default=str))


def force_weighted_slope(system, window_over_eps: float = 6.0) -> dict[str, float]:
    """φ_w of the simulation's own wall force and ridge, −Σ F_n H′(s) / Σ F_n (MODEL §5.4's
    definition with the fluid's capillary nodal forces in place of T; H′ in the reference frame,
    as in the linear model, and in the current frame H′/(1 + d_z′)), and the force angle
    atan(Σ F_z / Σ F_n) of the same nodal forces, all over |s − s_cl| ≤ window·ε.

    The forces are the capillary part of the fluid's wall reaction at the restored (accepted)
    state, handed to the solid's nodes by the conforming transfer; H′ is the solid's slope at
    those nodes (the mean of both edge quadratics at a vertex).
    """
    from soft_wetting.solid.observables import slope_at

    fluid, solid = system.fluid, system.solid
    nodal = -fluid.wall_reaction(capillary_only=True)  # force of the fluid on the wall
    to_solid = system.parts.force_transfer.forces_to_solid(np.reshape(nodal, (-1, 2)))
    coords = solid.interface_coordinates()[::2, 1]  # one row per component: take the nodes
    comm = system.comm
    s_all = np.concatenate(comm.allgather(coords))
    f_all = np.concatenate(comm.allgather(np.reshape(to_solid, (-1, 2))))
    s, H, d_t = system.wall_profile()
    frame = material_frame(system)
    s_cl = system.observer.row()["z_cl"] - frame["wall_dz_at_cl_over_ell"]
    near = np.abs(s_all - s_cl) <= window_over_eps * system.eps
    f_n = -f_all[near, 0]  # toward the fluid is −r in the tube
    f_z = f_all[near, 1]
    slopes = np.array([slope_at(s, H, x) for x in s_all[near]])
    # the same slope in the current frame: dH/dz = H'(s)/(1 + d_z'(s)), the wall the fluid sees
    stretch = 1.0 + np.array([slope_at(s, d_t, x) for x in s_all[near]])
    return {"phi_w_sim_deg": math.degrees(-float(np.sum(f_n * slopes) / np.sum(f_n))),
            "phi_w_sim_current_frame_deg": math.degrees(
                -float(np.sum(f_n * slopes / stretch) / np.sum(f_n))),
            "phi_force_nodal_deg": math.degrees(math.atan2(float(np.sum(f_z)),
                                                           float(np.sum(f_n)))),
            "capillary_force_normal_sum": float(np.sum(f_n)),
            **load_moments(s_all[near] - s_cl, f_n, system.eps, window_over_eps)}


def load_moments(xi: np.ndarray, f_n: np.ndarray, eps: float, window_over_eps: float
                 ) -> dict[str, float]:
    """Where the fluid's normal load sits and how wide it is, against the ideal T of §5.1.

    Nodal forces F_i = ∫T φ_i of P2 functions reproduce the first two moments of T exactly
    (Σφ_i s_i^k = s^k for k ≤ 2 on straight edges), so Σ F_i ξ_i / Σ F_i is the load's centroid
    relative to the contact point's material point and the second moment its rms width.
    """
    from soft_wetting.analytic import ridge

    total = float(np.sum(f_n))
    centre = float(np.sum(f_n * xi)) / total
    width = math.sqrt(float(np.sum(f_n * (xi - centre) ** 2)) / total)
    x = np.linspace(-window_over_eps * eps, window_over_eps * eps, 4001)
    T = np.asarray(ridge.traction(x, eps), dtype=float)
    ideal = math.sqrt(float(np.trapezoid(T * x**2, x) / np.trapezoid(T, x)))
    return {"load_centroid_minus_s_cl_over_ell": centre, "load_rms_width_over_eps": width / eps,
            "load_rms_width_ideal_over_eps": ideal / eps}


def cmd_state(args: argparse.Namespace) -> None:
    """The material-frame ridge observables of a run's latest checkpoint (runs made before the
    observables were patched in): rebuilds the system from the run's scene.toml, restores the
    checkpoint and prints the observables and the ridge profile against the model's."""
    from soft_wetting.analytic import ridge
    from soft_wetting.config.scales import derived_groups

    system, step, t = _restored(args.run, args.band)
    g = derived_groups(system.scene)
    out = {"run": args.run, "step": step, "t_over_tau": t, **system.observables(),
           **material_frame(system), **force_weighted_slope(system)}
    surface = system.solid.surface
    H = surface.values(system.solid.d_n)
    s_cl = out["z_cl"] - out["wall_dz_at_cl_over_ell"]
    window = np.abs(surface.s - s_cl) < 1.5
    xi = surface.s[window] - s_cl
    H_model = np.asarray(ridge.profile(xi, g.speed_ratio, g.alpha_s, g.eps_over_ell, 1.0))
    out["profile_rms_over_Hmax"] = float(np.sqrt(np.mean((H[window] - H_model) ** 2))
                                         / H_model.max())
    out["Hmax_model"] = float(H_model.max())
    if system.comm.rank == 0:  # the values are global; one rank reports them
        print(json.dumps(out, indent=1))
        path = ROOT / "benchmarks" / "results" / f"coupled_validation_state_{args.run}.json"
        path.write_text(json.dumps(out, indent=1))
        np.savetxt(ROOT / "benchmarks" / "results" / f"coupled_validation_profile_{args.run}.csv",
                   np.column_stack([xi, H[window], H_model]), delimiter=",",
                   header="xi_material_over_ell,H_over_ell,H_model_over_ell", comments="")
    system.close()


def cmd_solid(args: argparse.Namespace) -> None:
    """The solid alone on each run's own solid mesh, under the ideal phase-field traction T(z −
    z_m − V̄t) of MODEL §5.1, stepped like the run (Δt, end time): the ridge-tip slope at the
    load centre against −H′(0). Separates the solid's discretisation error from the coupled
    run's (whose traction is the fluid's)."""
    from mpi4py import MPI

    from soft_wetting.analytic import ridge
    from soft_wetting.config import load_scene
    from soft_wetting.config.scales import derived_groups
    from soft_wetting.coupling.system import solid_parameters
    from soft_wetting.mesh import tube_from_scene
    from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec

    comm = MPI.COMM_WORLD
    for name in args.runs:
        scene = load_scene(RUNS / name / "scene.toml")
        g = derived_groups(scene)
        part = tube_from_scene(scene, comm).parts["solid"]
        start = scene.geometry.meniscus_position * scene.geometry.length / g.ell
        layer = KelvinVoigtLayer(part.mesh, part.facet_tags, solid_parameters(scene),
                                 load=LoadSpec(kind="phase_field", start=start,
                                               speed=g.speed_ratio, eps_over_ell=g.eps_over_ell))
        dt = scene.time.dt_over_tau
        for _ in range(round(scene.time.end_time_over_tau / dt)):
            layer.step(dt)
        obs = layer.observables()
        tip, model = math.degrees(obs.phi_rad), math.degrees(float(
            ridge.rotation(g.speed_ratio, g.alpha_s, g.eps_over_ell)))
        if comm.rank == 0:
            print(f"{name}: solid alone, V̄ = {g.speed_ratio:g}, t = {layer.t:.3g}τ: tip "
                  f"{tip:.4f}° against −H′(0) = {model:.4f}° ({tip / model - 1:+.2%}); ridge "
                  f"height {obs.ridge_height:.4f}ℓ, lag {obs.ridge_lag:.4f}ℓ", flush=True)
        layer.destroy()


def _restored(run_name: str, band: float | None):
    """The coupled system of a run, restored from its latest checkpoint; its step and time."""
    from mpi4py import MPI

    from soft_wetting.config import load_scene
    from soft_wetting.coupling.system import CoupledSoftWetting
    from soft_wetting.io.checkpoint import Checkpointer

    run = RUNS / run_name
    if band is not None:
        widen_meniscus_band(band)
    system = CoupledSoftWetting(load_scene(run / "scene.toml"), MPI.COMM_WORLD)
    step, t, state = Checkpointer(run / "checkpoint", MPI.COMM_WORLD).load()
    system.restore_state(state["system"])
    return system, step, t


def isoline_profile(system) -> dict[str, float]:
    """φ_iso through the contact point over several windows (in ε): how the isoline bends."""
    from soft_wetting.fluid import observables as obs

    fluid, eps = system.fluid, system.eps
    r_cl, z_cl = obs.contact_points(fluid)[0]
    iso = obs.isoline_points(fluid)
    return {f"phi_iso_{lo:g}_{hi:g}eps_deg": math.degrees(
        obs.isoline_angle(iso, (r_cl, z_cl), (lo * eps, hi * eps)))
        for lo, hi in ((0.5, 1.5), (1.5, 3), (4, 8), (8, 16), (16, 32))}


def _probe_row(system, t: float) -> dict[str, float]:
    o = system.observables()
    return {"t_over_tau": t, **{k: o[k] for k in ("z_cl", "phi_iso_deg", "phi_force_deg",
                                                   "phi_ridge_tip_deg")},
            **force_weighted_slope(system), **isoline_profile(system)}


def cmd_continue(args: argparse.Namespace) -> None:
    """Continue a run's last state at another Δt (nothing written to the run): does the steady
    state depend on the step? Prints the observables every `--every` steps."""
    system, _, t = _restored(args.run, args.band)
    steps = int(round(args.duration / args.dt))
    for i in range(steps + 1):
        if i % args.every == 0 or i == steps:
            print(json.dumps(_probe_row(system, t)), flush=True)
        if i < steps:
            system.try_step(t, args.dt)
            system.accept()
            t += args.dt
    system.close()


def cmd_freeze(args: argparse.Namespace) -> None:
    """Freeze the wall and the inflow at a run's last state and let the fluid relax: the static
    relation of φ_iso and φ_w,sim on that same wall (is a gap static or dynamic?)."""
    system, _, t = _restored(args.run, args.band)
    fluid = system.fluid
    print(json.dumps({"state": "moving", **_probe_row(system, t)}), flush=True)
    fluid.set_inflow_speed(0.0)
    fluid.read(np.zeros_like(fluid.write()))
    for _ in range(args.steps):
        fluid.set_geometry(fluid.mesh.geometry.x[:, :2].copy(), args.dt)  # mesh velocity 0
        fluid.solve(args.dt)
        fluid.advance()
        t += args.dt
    print(json.dumps({"state": f"frozen wall, {args.steps} fluid steps",
                      **_probe_row(system, t)}), flush=True)
    system.close()


def _rows(path: Path) -> list[dict[str, float]]:
    with open(path) as fh:
        out = []
        for r in csv.DictReader(fh):
            row = {}
            for k, v in r.items():
                try:
                    row[k] = float(v)
                except (TypeError, ValueError):
                    row[k] = math.nan
            out.append(row)
        return out


def _stats(values: list[float]) -> tuple[float, float, float]:
    """Mean, min, max of the finite values."""
    v = [x for x in values if math.isfinite(x)]
    if not v:
        return math.nan, math.nan, math.nan
    return sum(v) / len(v), min(v), max(v)


def analyse_run(run: Path, window: float) -> dict[str, float]:
    """Late-time means of one run against the plane-strain model at the run's own α_s, ε/ℓ."""
    from soft_wetting.analytic import ridge
    from soft_wetting.config import load_scene
    from soft_wetting.config.scales import derived_groups

    g = derived_groups(load_scene(run / "scene.toml"))
    summary = {"alpha_s": g.alpha_s, "eps_over_ell": g.eps_over_ell, "speed_ratio": g.speed_ratio}
    if (run / "summary.json").exists():
        summary.update(json.loads((run / "summary.json").read_text()))
    rows = _rows(run / "metrics.csv")
    # keep the rows before the phase field first overshot (|c| > 1.2 or a jump of c by > 2 in
    # one step): the meniscus left the refined band (MODEL §12 resolution), see widen_meniscus_band
    bad = [i for i, r in enumerate(rows) if r["c_min"] < -1.2 or r["c_max"] > 1.2
           or r["max_phase_change"] > 2.0]
    truncated = bool(bad)
    t_cut = rows[bad[0]]["t_over_tau"] if truncated else math.nan
    if truncated:
        rows = rows[:bad[0]]
    t_end = rows[-1]["t_over_tau"]
    late = [r for r in rows if r["t_over_tau"] >= t_end - window]
    alpha_s, eps, speed = summary["alpha_s"], summary["eps_over_ell"], summary["speed_ratio"]
    # the mean contact-line speed over the window from z_cl (v_cl is noisy: cell hopping)
    v_mean = (late[-1]["z_cl"] - late[0]["z_cl"]) / max(late[-1]["t_over_tau"]
                                                       - late[0]["t_over_tau"], 1e-12)
    out: dict[str, float] = {
        "run": run.name, "V_bar": speed, "alpha_s": alpha_s, "eps_over_ell": eps,
        "fluid_dofs": summary.get("fluid_dofs"), "solid_dofs": summary.get("solid_dofs"),
        "t_end_over_tau": t_end, "window_over_tau": window, "steps": summary.get("steps"),
        "wall_time_s": summary.get("loop_wall_time_s"), "V_measured": v_mean,
        "status": summary.get("status", "failed" if truncated else "running")
        + (f" (rows before the phase-field overshoot at t = {t_cut:.2f}τ)" if truncated else ""),
    }
    for key in ("phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg", "ridge_height_over_ell",
                "ridge_lag_over_ell", "coupling_iterations", "wall_dz_at_cl_over_ell",
                "phi_ridge_tip_material_deg", "ridge_lag_material_over_ell", "v_cl"):
        mean, lo, hi = _stats([r.get(key, math.nan) for r in late])
        out[f"{key}_mean"], out[f"{key}_min"], out[f"{key}_max"] = mean, lo, hi
    # drift of the isoline angle over the window: is the motion steady?
    first = _stats([r["phi_iso_deg"] for r in late[: max(1, len(late) // 3)]])[0]
    last = _stats([r["phi_iso_deg"] for r in late[-max(1, len(late) // 3):]])[0]
    out["phi_iso_drift_deg"] = last - first
    for label, V in (("Vbar", speed), ("Vmeas", max(v_mean, 0.0))):  # the model needs V ≥ 0
        out[f"phi_w_deg_at_{label}"] = math.degrees(float(ridge.interface_rotation(
            V, alpha_s, eps)))
        out[f"phi_tip_deg_at_{label}"] = math.degrees(float(ridge.rotation(V, alpha_s, eps)))
    def rel(value: float, ref: float) -> float:
        return value / ref - 1.0 if ref > 0.0 else math.nan  # V̄ = 0: no relative error

    ref_w, ref_tip = out["phi_w_deg_at_Vbar"], out["phi_tip_deg_at_Vbar"]
    out["err_iso_vs_phi_w"] = rel(out["phi_iso_deg_mean"], ref_w)
    out["err_force_vs_phi_w"] = rel(out["phi_force_deg_mean"], ref_w)
    out["err_tip_vs_H0"] = rel(out["phi_ridge_tip_deg_mean"], ref_tip)
    out["err_tip_material_vs_H0"] = rel(out["phi_ridge_tip_material_deg_mean"], ref_tip)
    out["err_iso_vs_phi_w_at_Vmeas"] = rel(out["phi_iso_deg_mean"], out["phi_w_deg_at_Vmeas"])
    out["err_tip_material_vs_H0_at_Vmeas"] = rel(out["phi_ridge_tip_material_deg_mean"],
                                                 out["phi_tip_deg_at_Vmeas"])
    xi = np.linspace(-1.0, 1.0, 2001)
    H_model = np.asarray(ridge.profile(xi, speed, alpha_s, eps, 1.0))
    out["ridge_height_model"] = float(H_model.max())
    out["ridge_lag_model"] = float(xi[np.argmax(H_model)])
    out["static_height_analytic"] = float(ridge.profile([0.0], 0.0, alpha_s, eps, 1.0)[0])
    return out


def draw(runs: list[Path], results: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nrows = (len(runs) + 1) // 2
    fig, axes = plt.subplots(nrows, 2, figsize=(11, 3.6 * nrows), squeeze=False)
    for ax in axes.ravel()[len(runs):]:
        ax.set_visible(False)
    for ax, run, res in zip(axes.ravel(), runs, results, strict=False):
        rows = _rows(run / "metrics.csv")
        t = [r["t_over_tau"] for r in rows]
        for key, label, colour in (("phi_iso_deg", "isoline φ_iso", "C0"),
                                   ("phi_force_deg", "force φ_F", "C1"),
                                   ("phi_ridge_tip_deg", "ridge tip −H′ at s = z_cl", "C2"),
                                   ("phi_ridge_tip_material_deg",
                                    "ridge tip −H′ at s_cl = z_cl − d_z", "C3")):
            ax.plot(t, [r.get(key, math.nan) for r in rows], color=colour, lw=1, label=label)
        ax.axhline(res["phi_w_deg_at_Vbar"], color="C0", ls="--", lw=1, label="φ_w (model)")
        ax.axhline(res["phi_tip_deg_at_Vbar"], color="C3", ls="--", lw=1, label="−H′(0) (model)")
        ax.axvspan(res["t_end_over_tau"] - res["window_over_tau"], res["t_end_over_tau"],
                   color="0.9", zorder=0)
        ax.set_title(f"{res['run']}: V̄ = {res['V_bar']:g}, α_s = {res['alpha_s']:.3g}, "
                     f"ε/ℓ = {res['eps_over_ell']:.3g}", fontsize=8)
        ax.set_xlabel("t / τ")
        ax.set_ylabel("rotation [deg]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    FIGURES.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURES / "coupled_validation_phi.png", dpi=90)
    plt.close(fig)
    profiles = sorted((ROOT / "benchmarks" / "results").glob("coupled_validation_profile_*.csv"))
    if profiles:
        fig, ax = plt.subplots(figsize=(6, 4))
        for k, path in enumerate(profiles):
            data = np.loadtxt(path, delimiter=",", skiprows=1)
            name = path.stem.removeprefix("coupled_validation_profile_")
            ax.plot(data[:, 0], data[:, 1], color=f"C{k}", lw=1.5, label=f"{name}")
            ax.plot(data[:, 0], data[:, 2], color=f"C{k}", ls="--", lw=1, label="model")
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("ξ = s − s_cl [ℓ] (material coordinate)")
        ax.set_ylabel("H / ℓ")
        ax.set_title("ridge at the last checkpoint against the plane-strain model", fontsize=9)
        ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(FIGURES / "coupled_validation_profiles.png", dpi=90)
        plt.close(fig)


def cmd_analyse(args: argparse.Namespace) -> None:
    runs = sorted(p for p in RUNS.iterdir() if (p / "metrics.csv").exists()) \
        if RUNS.exists() else []
    if not runs:
        sys.exit(f"no finished runs in {RUNS}")
    windows = dict(item.split("=") for item in args.window_for)
    results = [analyse_run(run, float(windows.get(run.name, args.window))) for run in runs]
    CSV_OUT.parent.mkdir(parents=True, exist_ok=True)
    with open(CSV_OUT, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(results[0]))
        writer.writeheader()
        writer.writerows(results)
    cols = ("V_bar", "V_measured", "t_end_over_tau", "phi_iso_deg_mean", "phi_force_deg_mean",
            "phi_w_deg_at_Vbar", "phi_ridge_tip_deg_mean", "phi_ridge_tip_material_deg_mean",
            "phi_ridge_tip_material_deg_min", "phi_ridge_tip_material_deg_max",
            "phi_tip_deg_at_Vbar", "err_iso_vs_phi_w", "err_force_vs_phi_w", "err_tip_vs_H0",
            "err_tip_material_vs_H0", "phi_iso_drift_deg", "wall_dz_at_cl_over_ell_mean",
            "ridge_height_over_ell_mean", "ridge_height_model", "ridge_lag_material_over_ell_mean",
            "ridge_lag_model")
    width = max(len(r["run"]) for r in results)
    print(" ".join([f"{'run':>{width}s}"] + [f"{c:>12.12s}" for c in cols]))
    for r in results:
        print(" ".join([f"{r['run']:>{width}s}"] + [f"{r[c]:12.4g}" for c in cols]))
    drawn = [(run, res) for run, res in zip(runs, results, strict=True)
             if any(fnmatch.fnmatch(run.name, pattern) for pattern in args.plot)]
    if not drawn:
        sys.exit(f"--plot {args.plot} matches none of the runs")
    draw(*map(list, zip(*drawn, strict=True)))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="one coupled run")
    run.add_argument("--speed", type=float, required=True, help="V̄")
    run.add_argument("--end", type=float, default=6.0, help="simulated time [τ]")
    run.add_argument("--wall", type=float, default=1200.0, help="wall-time limit [s]")
    run.add_argument("--radius", type=float, default=15.0, help="R [ℓ]")
    run.add_argument("--thickness", type=float, default=5.0, help="h_s [ℓ]")
    run.add_argument("--length", type=float, default=30.0, help="L [ℓ]")
    run.add_argument("--h-cl", type=float, default=0.1, help="cell size at the contact line [ℓ]")
    run.add_argument("--dt", type=float, default=0.05, help="fixed time step [τ]")
    run.add_argument("--fields-every", type=int, default=0,
                     help="VTX fields and ridge profiles every N steps (0: never)")
    run.add_argument("--band", type=float, default=None,
                     help="half-width [ℓ] of the meniscus band at --interface-size "
                          "(default: the mesh module's 0.5ℓ)")
    run.add_argument("--interface-size", type=float, default=0.125,
                     help="cell size in the widened band [ℓ]")
    run.add_argument("--suffix", default="", help="appended to the run directory name")
    run.add_argument("--restart", action="store_true", help="continue from the checkpoint")
    run.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                     help="further scene overrides (e.g. mesh.refine_travel_over_ell=5)")
    run.set_defaults(func=cmd_run)
    st = sub.add_parser("state", help="material-frame observables of a run's last checkpoint")
    st.add_argument("run", help="run directory name under results/coupled_validation")
    st.add_argument("--band", type=float, default=None, help="as the run's --band")
    st.set_defaults(func=cmd_state)
    co = sub.add_parser("continue", help="continue a run's last state at another Δt")
    co.add_argument("run")
    co.add_argument("--dt", type=float, required=True, help="time step [τ]")
    co.add_argument("--duration", type=float, default=1.0, help="[τ]")
    co.add_argument("--every", type=int, default=10, help="print every N steps")
    co.add_argument("--band", type=float, default=None, help="as the run's --band")
    co.set_defaults(func=cmd_continue)
    fr = sub.add_parser("freeze", help="relax the fluid on a run's last wall, inflow off")
    fr.add_argument("run")
    fr.add_argument("--steps", type=int, default=10)
    fr.add_argument("--dt", type=float, default=0.1, help="time step [τ]")
    fr.add_argument("--band", type=float, default=None, help="as the run's --band")
    fr.set_defaults(func=cmd_freeze)
    so = sub.add_parser("solid", help="the solid alone on runs' meshes under the ideal traction")
    so.add_argument("runs", nargs="+", help="run directory names under results/coupled_validation")
    so.set_defaults(func=cmd_solid)

    ana = sub.add_parser("analyse", help="compare the finished runs with MODEL §5.4")
    ana.add_argument("--window", type=float, default=1.5, help="averaging window [τ]")
    ana.add_argument("--window-for", nargs="*", default=[], metavar="RUN=TAU",
                     help="another window for a named run")
    ana.add_argument("--plot", nargs="*", default=["*"], metavar="PATTERN",
                     help="draw only the runs whose names match (shell patterns); all by default")
    ana.set_defaults(func=cmd_analyse)
    args = parser.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
