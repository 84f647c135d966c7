"""The fluid's writers and figures: VTX fields (c, μ, p on P1; u on P2), the final phase field and
the time series of the main observables."""

from __future__ import annotations

import numpy as np


class FieldWriters(list):
    """The VTX writers of a run, with the collapsed functions they write (``functions``)."""


def field_writers(solver, rundir, active: bool):
    """One VTX writer per element family: (c, μ, p) on P1 and u on P2."""
    out = FieldWriters()
    if not active:
        return out
    from dolfinx.io import VTXWriter

    out.functions = {name: solver.field(name) for name in ("c", "mu", "u", "p")}
    out.append(VTXWriter(solver.comm, str(rundir.fields_dir / "phase.bp"),
                         [out.functions[k] for k in ("c", "mu", "p")], engine="BP4"))
    out.append(VTXWriter(solver.comm, str(rundir.fields_dir / "velocity.bp"),
                         [out.functions["u"]], engine="BP4"))
    return out


def write_fields(writers, solver, t: float) -> None:
    if not writers:
        return
    for name, fun in writers.functions.items():
        i = ("c", "mu", "u", "p").index(name)
        fun.x.array[:] = solver.x_old.x.array[solver.maps[i]]
    for w in writers:
        w.write(t)


def gather_phase(problem) -> tuple:
    """The final phase field's dof points and values, gathered on rank 0 (None elsewhere)."""
    solver = problem.solver
    c = solver.field("c", "old")
    coords = c.function_space.tabulate_dof_coordinates()[:, :2]
    n = c.function_space.dofmap.index_map.size_local
    return (solver.comm.gather(coords[:n], root=0), solver.comm.gather(c.x.array[:n], root=0))


def draw_figures(rundir, pts, vals) -> None:
    """Time series of the main observables and the final phase field (rank 0 draws)."""
    pts = np.concatenate(pts)
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vals = np.concatenate(vals)
    fig, ax = plt.subplots(figsize=(4, 6))
    tc = ax.tricontourf(pts[:, 0], pts[:, 1], vals, levels=np.linspace(-1.05, 1.05, 22))
    ax.tricontour(pts[:, 0], pts[:, 1], vals, levels=[0.0], colors="w")
    ax.set_aspect("equal")
    ax.set_xlabel("x[0] / ℓ")
    ax.set_ylabel("x[1] / ℓ")
    fig.colorbar(tc, ax=ax, label="c")
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "fluid_phase_final.png", dpi=120)
    plt.close(fig)
    with open(rundir.path / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    keys = [k for k in ("z_cl", "apex", "phi_iso_deg", "phi_force_deg", "rise_velocity",
                        "centre_y", "circularity", "cap_angle_deg", "mass_drift", "max_speed")
            if k in rows[0]]
    t = np.array([float(r["t"]) for r in rows])
    fig, axes = plt.subplots(len(keys), 1, figsize=(6, 1.6 * len(keys)), sharex=True)
    for ax, k in zip(np.atleast_1d(axes), keys, strict=True):
        ax.plot(t, [float(r[k]) for r in rows])
        ax.set_ylabel(k)
    np.atleast_1d(axes)[-1].set_xlabel("t / τ")
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "fluid_timeseries.png", dpi=120)
    plt.close(fig)
