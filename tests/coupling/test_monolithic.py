"""VALIDATION coupler rung 2: a converged partitioned step equals the monolithic solve of that step.

The tiny tube of `test_coupled_run.py` (7.5k fluid, 2.7k solid, 162 interface dofs; contact line
on the soft wall, ε = 0.125ℓ resolved by one cell), the meniscus pushed at V̄ = 1, Δt = 0.05 τ.
Two partitioned steps set up a moving state (wall already deformed, BDF2 with a d^{n−1}
history); step 3 is then solved twice from the same saved state: by the Dirichlet–Neumann
coupler to rel 1e-10, and monolithically (`soft_wetting.coupling.monolithic`: the fluid's
linearised step without its wall Dirichlet rows, the solid's step, velocity continuity through
the solid's time scheme and the transfer, the traction balance R_fluid + R_solid = 0 in the
interface rows; Newton on the wall reaction).

Tolerance. The converged partitioned state z_p solves every row of the monolithic system G(z) = 0
(each module solved its own rows) except the continuity rows u_wall = v_solid, where it leaves the
coupler's last residual r = x̃ − x, ‖r‖ ≤ τ = max(abs_tol, rel_tol‖x̃‖). Hence, to first order in
r, z_p − z_m = M⁻¹ E r with M the monolithic Jacobian and E the injection into the continuity
rows, so for every field q

    ‖q_p − q_m‖ ≤ ‖S_q‖₂ τ,     S_q = (q-rows of M⁻¹ E), computed here (162 solves);

the bound taken is 2‖S_q‖₂ τ (the factor covers the O(τ²) remainder and the modules' LU
round-off, whose rows leave ~3e-13 in G). For the interface velocity S = J(J − I)⁻¹ with J the
Jacobian of the DN map, so ‖S‖ ≤ ‖J‖/(1 − ‖J‖): the usual ‖x̃ − x*‖ ≤ ρ‖r‖/(1 − ρ), with the
step's own conditioning in place of a guessed contraction (‖S_velocity‖ = 0.11 here).

Measured (`pytest -s` prints them): differences 2e-4–1.2e-3 of the bounds with backward Euler
and 1e-2 with BDF2, for c, μ, u, p, d, the interface velocity and the wall force alike, e.g.
‖Δu‖ = 3.3e-12 against 7e-9 and ‖Δd‖ = 4e-15 against 4e-12. The ratios follow the actual final
residual ‖r‖/τ (6e-3 and 5e-2): the difference is the first-order image of r, not round-off.
Able to fail: the same comparison with the solid loaded by −(wall force) (a sign error in the
coupling, converged to 5e-13) or with the step stopped after its first iteration misses the
bounds by ≥ 7e8 in every quantity.
Serial only: the monolithic system is gathered from both modules' matrices into one serial LU.
"""

from __future__ import annotations

import numpy as np
import pytest

from soft_wetting.config import load_scene
from soft_wetting.testing.cases import TINY

pytestmark = pytest.mark.serial  # the monolithic gluing copies both modules' matrices to one LU

DT = 0.05  # τ
SPEED = 1.0  # V̄: a moving meniscus (the contact line advances ~0.3ε per step here)
TIGHT = 1e-10  # the coupling rel tolerance of the converged partitioned step
FIELDS = ("c", "mu", "u", "p", "d", "velocity", "force")


class FlippedLoad:
    """The solid side of the coupler, loaded with the wrong sign of the fluid's wall force."""

    def __init__(self, inner):
        self.inner = inner

    def read(self, values):
        self.inner.read(-np.asarray(values))

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.fixture(scope="module", params=[("backward_euler", "normal"), ("bdf2", "vector")],
                ids=["backward_euler-normal_load", "bdf2-vector_load"])
def case(request):
    """Two partitioned steps, the saved state, the monolithic step 3 and its sensitivities.

    Both of the solid's load directions are covered (one per time scheme, to keep the cost)."""
    from mpi4py import MPI

    from soft_wetting.coupling.monolithic import MonolithicCoupledStep
    from soft_wetting.coupling.system import CoupledSoftWetting

    scene = load_scene(overrides=[*TINY, f"forcing.speed_ratio={SPEED!r}",
                                  f"time.dt_over_tau={DT!r}", f"time.dt_max_over_tau={DT!r}",
                                  f"time.scheme={request.param[0]}",
                                  f"solid.interface_load={request.param[1]}"])
    system = CoupledSoftWetting(scene, MPI.COMM_WORLD)
    t = 0.0
    for _ in range(2):
        system.try_step(t, DT)
        system.accept()
        t += DT
    state = system.save_state()
    mono = MonolithicCoupledStep(system, DT)
    solution = mono.solve()
    z_m = mono.pack(solution.fluid_state, solution.solid_state)
    sensitivity = mono.continuity_sensitivity()  # M⁻¹ E at the solution, columns per wall dof
    yield {"system": system, "state": state, "t": t, "mono": mono, "solution": solution,
           "values": field_values(mono, z_m), "norms": field_operator_norms(mono, sensitivity)}
    system.close()


def field_values(mono, z) -> dict[str, np.ndarray]:
    """The compared quantities of a state z = (fluid x, solid w), in the modules' layouts."""
    fluid = mono.fluid
    out = {name: z[fluid.maps[i]] for i, name in enumerate(("c", "mu", "u", "p"))}
    w = z[mono.n_f:]
    out["d"] = w[np.asarray(mono.solid.v0_to_w)]
    out["velocity"] = mono.velocity(w)
    out["force"] = -mono.reaction(z[:mono.n_f])
    return out


def field_operator_norms(mono, S) -> dict[str, float]:
    """‖S_q‖₂ of each compared quantity q (linearised about the monolithic solution)."""
    fluid = mono.fluid
    blocks = {name: S[fluid.maps[i]] for i, name in enumerate(("c", "mu", "u", "p"))}
    blocks["d"] = S[mono.n_f + np.asarray(mono.solid.v0_to_w)]
    blocks["velocity"] = mono.c0 * (mono.T @ S[mono.n_f + mono.solid_rows])
    blocks["force"] = -(mono.reaction_jacobian @ S[:mono.n_f])
    return {name: float(np.linalg.norm(block, 2)) for name, block in blocks.items()}


def partitioned(case, rel_tol: float, flip: bool = False):
    """Step 3 by the coupler from the saved state; returns (report metrics, z_p, threshold τ)."""
    system = case["system"]
    system.restore_state(case["state"])
    coupler = system.coupler
    coupler.rel_tol, coupler.abs_tol = rel_tol, 1e-15
    solid_side = coupler.solid
    if flip:
        coupler.solid = FlippedLoad(solid_side)
    try:
        result = system.try_step(case["t"], DT)
    finally:
        coupler.solid = solid_side
    mono = case["mono"]
    z_p = mono.pack(system.fluid.x.x.array.copy(), system.solid.w.x.array.copy())
    x_tilde = system.parts.force_transfer.values_to_fluid(
        system.solid.write().reshape(-1, 2)).ravel()
    tau = max(coupler.abs_tol, rel_tol * float(np.linalg.norm(x_tilde)))
    return result.metrics, z_p, tau


def mismatch(case, z_p, tau) -> dict[str, float]:
    """‖q_p − q_m‖ / (2‖S_q‖₂ τ) per quantity: ≤ 1 where the step is the monolithic one."""
    values = field_values(case["mono"], z_p)
    return {q: float(np.linalg.norm(values[q] - case["values"][q]))
            / (2.0 * case["norms"][q] * tau) for q in FIELDS}


def report(case, label, metrics, z_p, ratios) -> None:
    """The measured numbers (shown by `pytest -s`; docs/coupling.md quotes them)."""
    values = field_values(case["mono"], z_p)
    diffs = {q: np.linalg.norm(values[q] - case["values"][q]) for q in FIELDS}
    print(f"\n{case['system'].scene.time.scheme}, {case['system'].scene.solid.interface_load}, "
          f"{label}: {metrics['coupling_iterations']} "
          f"iterations, |r| = {metrics['coupling_residual']:.2e}")
    for q in FIELDS:
        print(f"  {q:8s} |q| = {np.linalg.norm(case['values'][q]):.3g}  |S_q| = "
              f"{case['norms'][q]:.3g}  |dq| = {diffs[q]:.2e}  |dq|/bound = {ratios[q]:.2e}")


def test_monolithic_newton_converges(case):
    """The reference itself: Newton on the glued step reaches round-off (quadratically)."""
    corrections = case["solution"].newton_corrections
    print(f"\nNewton corrections |dz|/|z|: {', '.join(f'{c:.1e}' for c in corrections)}")
    assert corrections[-1] <= 1e-13 and len(corrections) <= 8, corrections


def test_converged_partitioned_step_equals_the_monolithic_step(case):
    metrics, z_p, tau = partitioned(case, TIGHT)
    assert metrics["coupling_residual"] <= tau  # the coupler's own guarantee
    ratios = mismatch(case, z_p, tau)
    report(case, "converged", metrics, z_p, ratios)
    assert max(ratios.values()) <= 1.0, ratios
    # the comparison is not vacuous: the bounds are far below the quantities compared
    for q in FIELDS:
        assert 2.0 * case["norms"][q] * tau < 1e-6 * np.linalg.norm(case["values"][q]), q


def test_partitioned_state_leaves_only_the_continuity_residual(case):
    """Row by row: G(z_p) vanishes in the fluid rows and in the traction-balance (solid) rows to
    LU round-off, and in the continuity rows it is the coupler's last residual r."""
    mono = case["mono"]
    metrics, z_p, _ = partitioned(case, TIGHT)
    G = mono.residual(z_p)
    continuity = np.linalg.norm(G[mono.wall])
    assert continuity == pytest.approx(metrics["coupling_residual"], rel=1e-6, abs=1e-14)
    others = np.delete(G, mono.wall)
    # LU round-off leaves ~3e-13 (measured); the flipped load sign leaves 2‖force‖ ≈ 3.6 here
    assert np.linalg.norm(others) <= 1e-10, np.linalg.norm(others)


@pytest.mark.parametrize("wrong", ["load sign flipped", "one iteration"])
def test_a_wrong_coupling_misses_the_monolithic_step(case, wrong):
    if wrong == "one iteration":  # rel_tol = 1 accepts the first evaluation whatever it is
        metrics, z_p, _ = partitioned(case, 1.0)
        assert metrics["coupling_iterations"] == 1
    else:
        metrics, z_p, tau = partitioned(case, TIGHT, flip=True)
        assert metrics["coupling_residual"] <= tau  # it converges, to another state
    # judged by the bounds of the tight tolerance, as the converged step above
    tau = TIGHT * float(np.linalg.norm(case["values"]["velocity"]))
    ratios = mismatch(case, z_p, tau)
    report(case, wrong, metrics, z_p, ratios)
    assert ratios["velocity"] > 1e5 and ratios["d"] > 1e5, ratios
