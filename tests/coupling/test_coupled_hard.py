"""Hard cases of the coupled run with the real solvers, on the tiny tube (issue 11).

Each case either stays stable — the phase field bounded, ∫c balanced, the coupling converged on
every step, the fluid mesh far from crushing — or stops with a `SolverError` naming the cause and
leaves a checkpoint. Failures are injected by wrapping the modules of the `CoupledSoftWetting`
that the coupled driver builds (`inject` below): the production code runs unchanged, the test
only swaps a module's method for one that misbehaves.

Scene: `soft_wetting.testing.cases.TINY` (4ℓ × 12ℓ tube, 4ℓ wall, ε = h = 0.125ℓ at the meniscus,
Δt = 0.05τ fixed), run by `run_scene` into `<tmp>/hard`. docs/reliability.md lists every case.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from test_coupled_run import numeric, rows

from soft_wetting.config import load_scene
from soft_wetting.errors import SolverError
from soft_wetting.run import run_scene
from soft_wetting.testing.cases import ELL, TINY  # the standard tiny tube

RUN_ID = "hard"
# ∫ r dr dz over the fluid (R = 4ℓ, L = 12ℓ): the scale of the r-weighted ∫c balance
VOLUME = 4.0**2 / 2 * 12.0
MAX_ITERATIONS = 30  # coupling.max_iterations, the default
CELL = 0.125  # ℓ, the cell size at the contact line


def scene(*extra):
    return load_scene(overrides=[*TINY, f'output.run_id="{RUN_ID}"', *extra])


def run(out, comm, *extra, **kwargs):
    """Run the tiny coupled scene; the summary and the metrics rows (numbers)."""
    summary = run_scene(scene(*extra), out=out, comm=comm, **kwargs)
    return summary, [numeric(r) for r in rows(out / RUN_ID)]


def assert_stable(summary, metrics, steps, c_excess, drift):
    """The run reached its end time in `steps` steps, each with a converged coupling, |c| ≤
    1 + c_excess, |∫c balance| ≤ drift·VOLUME, and no cell below half its reference area (the
    crush limit is 0.05)."""
    assert summary["status"] == "end_time" and summary["steps"] == steps == len(metrics)
    for r in metrics:
        step = int(r["step"])
        assert 1 <= r["coupling_iterations"] < MAX_ITERATIONS, step
        assert math.isfinite(r["coupling_residual"]), step
        assert -1.0 - c_excess <= r["c_min"] and r["c_max"] <= 1.0 + c_excess, (step, r)
        assert abs(r["mass_drift"]) <= drift * VOLUME, (step, r["mass_drift"])
        assert r["mesh_quality"] > 0.5, step
        assert math.isfinite(r["z_cl"]) and math.isfinite(r["ridge_height_over_ell"]), step


def checkpoint_step(out) -> int:
    """The step of the newest complete checkpoint (latest.json), and its rank files exist."""
    folder = out / RUN_ID / "checkpoint"
    latest = json.loads((folder / "latest.json").read_text())
    for rank in range(latest["ranks"]):
        assert (folder / latest["folder"] / f"rank_{rank}.h5").is_file()
    return latest["step"]


def assert_failed_summary(out, cause: str, step: int) -> None:
    """summary.json says the run failed, why (`cause` in it), and where its checkpoint is, so a
    sweep can tell this point from an interrupted one."""
    summary = json.loads((out / RUN_ID / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert summary["cause"].startswith("SolverError") and cause in summary["cause"], summary
    assert summary["checkpoint"]["step"] == step
    assert summary["driver"] == "coupled"


@pytest.fixture
def inject(monkeypatch):
    """`inject(hook)`: the coupled driver builds its system, then `hook(system)` wraps parts of
    it; returns the list that receives the built system."""
    import soft_wetting.coupling.driver as driver

    built = []

    def install(hook):
        base = driver.CoupledSoftWetting

        class Injected(base):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                hook(self)
                built.append(self)

        monkeypatch.setattr(driver, "CoupledSoftWetting", Injected)
        return built

    return install


# ------------------------------------------------------------------------- stable hard cases
# Each: overrides, steps, then the c excess and the ∫c drift (fraction of VOLUME) allowed: about
# 2.5× the largest measured on 1 rank over the run's steps (a different partition changes only
# round-off and the coupling residual, rel 1e-6).
STABLE = {
    # V̄ = 30, the fast regime: Δt = 0.001τ moves the contact line 0.02–0.03ℓ (≤ 1/4 cell) per
    # step. Measured: |c| − 1 ≤ 1.4e-3, drift ≤ 2.0e-6, ≤ 3 coupling iterations.
    "fast_v30": (["forcing.speed_ratio=30.0", "time.dt_over_tau=0.001",
                  "time.dt_max_over_tau=0.001", "time.end_time_over_tau=0.006"], 6, 4e-3, 5e-6),
    # η_s → 0: the elastic wall takes its load at once (ridge 0.24ℓ in the first step), the
    # hardest ratio for Dirichlet–Neumann. Measured: 2.2e-4, 2.7e-4, ≤ 7 iterations, mesh 0.70.
    "elastic": (["solid.model=elastic", "forcing.speed_ratio=0.3",
                 "time.end_time_over_tau=0.15"], 3, 6e-4, 7e-4),
    # α_s = 1: a wall 1ℓ thick, four 0.25ℓ cells across. Measured: 2.3e-4, 1.8e-5.
    "alpha_s_1": ([f"geometry.wall_thickness={ELL!r}", "mesh.wall_size_over_ell=0.25",
                   "forcing.speed_ratio=0.3", "time.end_time_over_tau=0.15"], 3, 6e-4, 5e-5),
    # ε = h = 0.25ℓ: the interface on one cell of the coarsest mesh the scene check allows
    # (h ≤ ε). Measured: 1.5e-4, 3.7e-5.
    "eps_equals_h": ([f"fluid.interface_width={0.25 * ELL!r}",
                      "mesh.contact_line_size_over_ell=0.25", "mesh.interface_size_over_ell=0.25",
                      "forcing.speed_ratio=0.3", "time.end_time_over_tau=0.15"], 3, 4e-4, 1e-4),
    # The translating frame (coupling.frame): the wall streams through the mesh at −V_f.
    # V̄ = 30 with V_f = V̄. Measured: |c| − 1 ≤ 9.8e-4, drift ≤ 3.3e-6, ≤ 3 iterations.
    "fast_v30_translating": (["frame.kind=translating", "forcing.speed_ratio=30.0",
                              "time.dt_over_tau=0.001", "time.dt_max_over_tau=0.001",
                              "time.end_time_over_tau=0.006"], 6, 2.5e-3, 8e-6),
    # The elastic wall under a frame that follows the contact line (V_f changes every step, so
    # the solid refactorises every step). Measured: 2.8e-5, 2.6e-4, ≤ 6 iterations, mesh 0.70.
    "elastic_following": (["frame.kind=translating", "frame.velocity=contact_line",
                           "solid.model=elastic", "forcing.speed_ratio=0.3",
                           "time.end_time_over_tau=0.15"], 3, 1e-4, 7e-4),
}


@pytest.mark.parametrize("case", sorted(STABLE))
def test_hard_case_stays_stable(mpi_tmp_path, comm, case):
    extra, steps, c_excess, drift = STABLE[case]
    summary, metrics = run(mpi_tmp_path, comm, *extra)
    assert_stable(summary, metrics, steps, c_excess, drift)
    z = [6.0] + [r["z_cl"] for r in metrics]
    assert z[-1] > z[0]  # pushed at V̄ > 0: the contact line advances
    if case.startswith("fast_v30"):
        # the step was chosen so: ≤ a quarter cell per step (measured ≤ 0.028ℓ = 0.23 cell)
        assert max(np.diff(z)) <= 0.25 * CELL
    if case == "alpha_s_1":
        assert summary["alpha_s"] == pytest.approx(1.0)
    if case.startswith("elastic"):
        # the elastic wall takes its ridge at once: measured 0.24ℓ after one step, against
        # 0.022ℓ for the Kelvin–Voigt wall
        assert metrics[0]["ridge_height_over_ell"] > 0.15
    for r in metrics:
        assert abs(r["phi_iso_deg"]) < 45.0  # no wild interface


def test_step_ten_times_the_accurate_one(mpi_tmp_path, comm):
    """Δt = 0.5τ (10× the tiny tube's 0.05τ) at V̄ = 0.3: the interface would move 0.92 (in c)
    in one step, over the rejection threshold 0.5 of the fluid driver. Fixed Δt: a clean stop
    naming the phase field, with the step-0 checkpoint. Adaptive: retried with 0.25τ, which
    passes, then the step shrinks and the run reaches its end stable.
    """
    big = ["forcing.speed_ratio=0.3", "time.dt_over_tau=0.5", "time.dt_max_over_tau=0.5",
           "time.end_time_over_tau=0.5"]
    with pytest.raises(SolverError, match=r"phase field changed by .* > 0\.5 in one step") as info:
        run(mpi_tmp_path / "fixed", comm, *big)
    assert "checkpoint at step 0" in str(info.value)
    assert checkpoint_step(mpi_tmp_path / "fixed") == 0
    assert_failed_summary(mpi_tmp_path / "fixed", "phase field changed by", 0)
    summary, metrics = run(mpi_tmp_path / "adaptive", comm, *big, "time.adaptive=true",
                           "time.dt_min_over_tau=0.01")
    assert summary["retries"] >= 1 and metrics[0]["dt_over_tau"] == pytest.approx(0.25)
    assert summary["t_over_tau"] == pytest.approx(0.5)
    # measured (3 steps): |c| − 1 ≤ 3.4e-3, drift ≤ 1.4e-3 VOLUME, ≤ 6 iterations, mesh 0.76
    assert_stable(summary, metrics, len(metrics), 1e-2, 4e-3)


def chord_angle(theta: float, radius: float = 4.0, window=(0.5, 1.0)) -> float:
    """φ_iso (degrees) of the sharp equilibrium cap at θ: the driver's least-squares slope
    through the contact point over δ ∈ `window` from the wall (4ε–8ε), not the tangent θ − 90°."""
    cos_t, sin_t = math.cos(math.radians(theta)), math.sin(math.radians(theta))
    rho = radius / abs(cos_t)
    dn = np.linspace(*window, 201)
    dz = -math.copysign(1.0, cos_t) * (np.sqrt(rho**2 - (radius - dn) ** 2) - rho * sin_t)
    return math.degrees(math.atan(np.dot(dn, dz) / np.dot(dn, dn)))


@pytest.mark.parametrize("theta", [30.0, 150.0])
def test_contact_angle_far_from_ninety_stays_stable(mpi_tmp_path, comm, theta):
    """θ = 30° and 150° on the soft wall, V̄ = 0.3, three steps from the equilibrium cap (the
    refined band widened to hold its 2.31ℓ depth). Started flat, the first step threw c into
    [−5.7, 4.2] and stopped the run. Measured on 1 rank: |c| − 1 ≤ 0.066 (a wall node on the
    far side of the contact line, from the first step on), drift ≤ 1.05e-4 VOLUME, ≤ 5
    coupling iterations, mesh ≥ 0.95; φ_iso within 0.2° of the sharp cap's after step 1 and
    1.3° after step 3 (the advancing line and the profile's relaxation). Bounds: 2.5× those.
    """
    summary, metrics = run(mpi_tmp_path, comm, "forcing.speed_ratio=0.3",
                           f"fluid.contact_angle_deg={theta!r}",
                           "mesh.interface_band_over_ell=2.4", "time.end_time_over_tau=0.15")
    assert_stable(summary, metrics, 3, 0.16, 2.6e-4)
    for r in metrics:
        assert r["phi_iso_deg"] == pytest.approx(chord_angle(theta), abs=3.2), r["step"]
    assert metrics[0]["phi_iso_deg"] == pytest.approx(chord_angle(theta), abs=0.5)


# ------------------------------------------------------------------------- injected failures
def test_forced_coupling_divergence_retries_to_dt_min(mpi_tmp_path, comm, inject):
    """The solid's interface velocity grows tenfold on every call (an unstable partner): the
    coupler reports divergence, the loop halves Δt from 0.05τ until the next half would be below
    dt_min = 0.005τ, then stops with a SolverError naming the coupling and a checkpoint."""
    from soft_wetting.coupling.errors import CouplingDivergence

    tried = []

    def diverging(system):
        write, step, gain = system.solid.write, system.coupler.step, [1.0]

        def growing():
            gain[0] *= 10.0
            return write() + gain[0]

        def recorded(dt=None, **kwargs):  # each trial step starts its growth afresh
            tried.append(dt)
            gain[0] = 1.0
            return step(dt, **kwargs)

        system.solid.write = growing
        system.coupler.step = recorded

    inject(diverging)
    with pytest.raises(SolverError, match="dt_min_over_tau = 0.005") as info:
        run(mpi_tmp_path, comm, "forcing.speed_ratio=0.3", "time.adaptive=true",
            "time.dt_min_over_tau=0.005")
    assert isinstance(info.value.__cause__, CouplingDivergence)
    message = str(info.value)
    assert "coupling step 1: residual grew in each of the last 3 iterations" in message
    assert "checkpoint at step 0" in message
    assert tried == pytest.approx([0.05, 0.025, 0.0125, 0.00625])
    assert checkpoint_step(mpi_tmp_path) == 0
    assert_failed_summary(mpi_tmp_path, "residual grew", 0)


def failing_fluid(fail):
    """A hook whose fluid solve raises a SolverError on the calls `fail(n)` says (n = 1, 2, …)."""

    def hook(system):
        solve, calls = system.fluid.solve, [0]

        def flaky(*args, **kwargs):
            calls[0] += 1
            if fail(calls[0]):
                raise SolverError(f"injected fluid failure at call {calls[0]}")
            return solve(*args, **kwargs)

        system.fluid.solve = flaky

    return hook


ADAPTIVE = ["forcing.speed_ratio=0.3", "time.adaptive=true", "time.dt_min_over_tau=0.01",
            "time.end_time_over_tau=0.15"]


def test_solver_failure_in_the_middle_of_a_step_is_retried(mpi_tmp_path, comm, inject):
    """The fluid solve fails on its 2nd call, inside the first step's coupling iteration: the
    step is retried with Δt/2 and the run goes on; its trajectory stays that of the undisturbed
    run up to the time-step error."""
    reference, _ = run(mpi_tmp_path / "reference", comm, *ADAPTIVE)
    assert reference["retries"] == 0
    inject(failing_fluid(lambda n: n == 2))
    summary, metrics = run(mpi_tmp_path / "retried", comm, *ADAPTIVE)
    assert summary["retries"] == 1
    assert metrics[0]["dt_over_tau"] == pytest.approx(0.025)
    assert summary["t_over_tau"] == pytest.approx(0.15)
    # measured (4 steps): |c| − 1 ≤ 2.2e-4, drift ≤ 6.0e-5 VOLUME
    assert_stable(summary, metrics, len(metrics), 6e-4, 1.5e-4)
    # the contact line advanced monotonically to where the undisturbed run put it: measured
    # 2.9e-4ℓ apart in z_cl and 0.7 % in ridge height (4 steps from 0.025τ on against 3 ×
    # 0.05τ: the time-step error); allowed about 3× that
    z = [r["z_cl"] for r in metrics]
    assert all(b > a for a, b in zip(z[:-1], z[1:], strict=True))
    assert summary["final"]["z_cl"] == pytest.approx(reference["final"]["z_cl"], abs=1e-3)
    assert summary["final"]["ridge_height_over_ell"] == pytest.approx(
        reference["final"]["ridge_height_over_ell"], rel=0.02)


def test_solver_failing_always_stops_at_dt_min(mpi_tmp_path, comm, inject):
    inject(failing_fluid(lambda n: True))
    with pytest.raises(SolverError, match="dt_min_over_tau = 0.01") as info:
        run(mpi_tmp_path, comm, *ADAPTIVE)
    message = str(info.value)
    assert "injected fluid failure" in message and "checkpoint at step 0" in message
    assert "dt = 0.0125 τ" in message  # 0.05 → 0.025 → 0.0125; the next half is below 0.01
    assert checkpoint_step(mpi_tmp_path) == 0
    assert_failed_summary(mpi_tmp_path, "injected fluid failure", 0)


def test_a_crushing_wall_pull_stops_without_committing_the_mesh(mpi_tmp_path, comm, inject):
    """From step 3 on the wall displacement handed to the mesh motion is pushed 4.5ℓ inward
    (past the axis at 4ℓ): every retry would invert the fluid mesh, so the run stops naming the
    mesh, with the checkpoint and the mesh of step 2."""
    committed = {}

    def crushing(system):
        displacement, accept = system.solid.interface_displacement, system.accept
        accepted = [0]

        def pulled():
            d = displacement().reshape(-1, 2).copy()
            if accepted[0] >= 2:
                d[:, 0] -= 4.5
            return d.ravel()

        def counted():
            accept()
            accepted[0] += 1
            committed[accepted[0]] = system.fluid.mesh.geometry.x.copy()

        system.solid.interface_displacement = pulled
        system.accept = counted
        committed["system"] = system

    inject(crushing)
    with pytest.raises(SolverError, match="fluid mesh would crush a cell") as info:
        run(mpi_tmp_path, comm, "forcing.speed_ratio=0.3", "time.adaptive=true",
            "time.dt_min_over_tau=0.01")
    assert "step 3" in str(info.value) and "checkpoint at step 2" in str(info.value)
    assert checkpoint_step(mpi_tmp_path) == 2
    system = committed["system"]
    # the mesh is still that of step 2, and no cell of it is inverted
    np.testing.assert_array_equal(system.fluid.mesh.geometry.x, committed[2])
    ratio = system.motion.area_ratios(system.fluid.mesh.geometry.x)
    assert ratio.min() > 0.5  # measured ≈ 0.92 after two steps (the row's mesh_quality)
    assert_failed_summary(mpi_tmp_path, "crush", 2)


# ----------------------------------------------------------- a kill inside a checkpoint write
KILLED = """
import pathlib, sys, time
from soft_wetting.config import load_scene
from soft_wetting.io import checkpoint
from soft_wetting.run import run_scene

marker, out, overrides = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3:]
write, calls = checkpoint.write_state, []


def held(group, state):
    # the third checkpoint (step 3): its temporary rank file is open and still empty
    if group.name == "/":
        calls.append(1)
        if len(calls) == 3:
            marker.write_text("writing")
            waited = time.monotonic()
            while marker.exists() and time.monotonic() - waited < 120:
                time.sleep(0.02)
    write(group, state)


checkpoint.write_state = held
summary = run_scene(load_scene(overrides=overrides), out=out)
print("STATUS", summary["status"], summary["steps"])
"""


KILL_RUN = ["forcing.speed_ratio=0.3", "time.end_time_over_tau=0.2", "output.checkpoint_every=1"]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The metrics rows of the run that `test_killed_inside_a_checkpoint_write_restarts` kills."""
    summary, metrics = run(tmp_path_factory.mktemp("uninterrupted"), None, *KILL_RUN)
    assert summary["steps"] == 4
    return metrics


@pytest.mark.serial
# SIGTERM is `slow` (≈ 40 s with the shared run on a loaded machine): its graceful stop is also
# shown by tests/unit/test_timeloop.py::test_sigterm_ends_the_run_cleanly_with_a_checkpoint, while
# SIGKILL alone exercises the restart from the previous complete checkpoint.
@pytest.mark.parametrize("sig", [pytest.param("SIGTERM", marks=pytest.mark.slow), "SIGKILL"])
def test_killed_inside_a_checkpoint_write_restarts(tmp_path, uninterrupted, sig):
    """A run (checkpoint every step, 4 steps) is signalled while its step-3 checkpoint is
    half-written. SIGTERM (Slurm's time limit): the write completes, the run ends "terminated"
    after step 3 with a complete checkpoint. SIGKILL (a hard kill): the temporary rank file
    stays behind and latest.json still names step 2. Either way `--restart` continues from the
    newest complete checkpoint and reproduces the uninterrupted trajectory."""
    extra = KILL_RUN
    marker = tmp_path / "writing"
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", KILLED, str(marker), str(out),
                             *TINY, f'output.run_id="{RUN_ID}"', *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while not marker.exists():
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            assert time.monotonic() < deadline
            time.sleep(0.05)
        folder = out / RUN_ID / "checkpoint"
        assert (folder / "step_00000003" / ".rank_0.h5.tmp").exists()
        proc.send_signal(getattr(signal, sig))
        time.sleep(0.5)  # SIGTERM: the handler has run before the write resumes
        marker.unlink()
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    if sig == "SIGTERM":
        assert proc.returncode == 0, stderr[-2000:]
        assert "STATUS terminated 3" in stdout
        assert checkpoint_step(out) == 3
        assert not list(folder.rglob("*.tmp"))
    else:
        assert proc.returncode == -signal.SIGKILL
        assert checkpoint_step(out) == 2
        assert (folder / "step_00000003" / ".rank_0.h5.tmp").exists()
        assert not (folder / "step_00000003" / "rank_0.h5").exists()
    restarted, restarted_rows = run(out, None, *extra, restart=True)
    assert restarted["status"] == "end_time" and restarted["steps"] == 4
    assert checkpoint_step(out) == 4
    assert [r["step"] for r in restarted_rows] == [r["step"] for r in uninterrupted]
    for ra, rb in zip(uninterrupted, restarted_rows, strict=True):
        for key in ("z_cl", "phi_iso_deg", "ridge_height_over_ell"):
            # the same arrays restored: equal far below the coupling tolerance 1e-6
            assert rb[key] == pytest.approx(ra[key], rel=1e-6, abs=1e-9), key
