"""Dirichlet–Neumann coupler on fake linear solvers with a known fixed point (VALIDATION coupler 1).

Fake fluid: traction t = −F (v − g(t_{n+1})), F SPD (a viscous wall resistance, g an imposed
flow). Fake solid: v = C (t − k d_n), d_{n+1} = d_n + Δt v (a Kelvin–Voigt-like compliance with
memory). Composed map H(v) = J v + const with J = −C F, whose eigenvalues are −μ_i, μ_i > 0; the
contraction of plain Dirichlet–Neumann is ρ = max μ_i, tuned by scaling C. Constant relaxation
then has the error propagator (1 − ω) I + ω J, i.e. the rate max_i |1 − ω (1 + μ_i)|.

The interface dofs are split over the ranks of COMM_WORLD (unevenly when n is odd); each fake
gathers the global vector for its matrix product, as a real module would assemble. The fakes
are `soft_wetting.testing.fakes`, shared with benchmarks/coupling_fake.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mpi4py import MPI

from soft_wetting.config.schema import Coupling
from soft_wetting.coupling import (
    IQNILS,
    Aitken,
    ConstantPredictor,
    ConstantRelaxation,
    CouplingDivergence,
    CouplingNotConverged,
    DirichletNeumannCoupler,
    InterfaceNorm,
    InterfaceSolver,
    LinearPredictor,
    NoPredictor,
    coupler_from_config,
    filtered_qr,
    make_predictor,
)
from soft_wetting.testing.fakes import Layout, fake_pair

WORLD = MPI.COMM_WORLD


def run(coupler: DirichletNeumannCoupler, fluid, solid, dts):
    reports = []
    for dt in dts:
        fluid.dt = solid.dt = dt
        reports.append(coupler.step(dt))
    return reports


def make_coupler(fluid, solid, accelerator, predictor=None, comm=WORLD, **kwargs):
    kwargs.setdefault("abs_tol", 1e-14)
    kwargs.setdefault("rel_tol", 1e-10)
    kwargs.setdefault("max_iterations", 200)
    return DirichletNeumannCoupler(fluid, solid, accelerator,
                                   ConstantPredictor() if predictor is None else predictor,
                                   comm=comm, **kwargs)


def test_fakes_satisfy_the_protocol():
    fluid, solid, _ = fake_pair(4)
    assert isinstance(fluid, InterfaceSolver) and isinstance(solid, InterfaceSolver)


def test_interface_norm_equals_serial_norm():
    rng = np.random.default_rng(3)
    a_full, b_full, block = rng.normal(size=13), rng.normal(size=13), rng.normal(size=(13, 4))
    layout, norm = Layout(13, WORLD), InterfaceNorm(WORLD)
    a, b = layout.local(a_full), layout.local(b_full)
    # Sums of 13 O(1) products: round-off ~1e-15 whatever the split.
    assert norm.dot(a, b) == pytest.approx(a_full @ b_full, rel=1e-13)
    assert norm.norm(a) == pytest.approx(np.linalg.norm(a_full), rel=1e-13)
    assert np.allclose(norm.column_dots(block[layout.rows], b), block.T @ b_full, rtol=1e-13)
    assert norm.global_size(a) == 13


@pytest.mark.parametrize("rho, omega", [(0.5, 1.0), (3.0, 0.45)])
def test_constant_relaxation_rate_matches_theory(rho, omega):
    # Symmetric J with eigenvalues −ρ·{1, 0.5, …}: the two largest |1 − ω(1 + μ)| differ by a
    # factor ≥ 1.9, so after 30 iterations the measured ratio equals the largest one to ~1e-8.
    spectrum = rho * np.array([1.0, 0.5, 0.4, 0.3, 0.2, 0.1, 0.1, 0.15, 0.25])
    fluid, solid, mu = fake_pair(spectrum.size, spectrum=spectrum)
    predicted = np.abs(1.0 - omega * (1.0 + mu))
    assert np.sort(predicted)[-2] < predicted.max() / 1.9
    coupler = make_coupler(fluid, solid, ConstantRelaxation(omega), NoPredictor(), rel_tol=1e-11)
    (report,) = run(coupler, fluid, solid, [0.1])
    norms = report.residual_norms
    assert report.converged and len(norms) > 30
    measured = (norms[-1] / norms[-11]) ** 0.1
    assert measured == pytest.approx(predicted.max(), rel=1e-4)


def test_plain_dirichlet_neumann_diverges_above_unit_contraction_and_says_so():
    fluid, solid, _ = fake_pair(9, rho=3.0)
    coupler = make_coupler(fluid, solid, ConstantRelaxation(1.0), NoPredictor())
    with pytest.raises(CouplingDivergence, match=r"iteration \d+") as info:
        run(coupler, fluid, solid, [0.1])
    report = info.value.report
    # Growth by ~3 per iteration: 3 consecutive growths by >= 10x total show up by iteration 5.
    assert not report.converged and report.iterations <= 5
    assert f"{report.residual_norms[-1]:.3e}" in str(info.value)
    assert fluid.advances == 0 and coupler.steps_accepted == 0


def test_stall_raises_not_converged_with_iterations_and_residual():
    fluid, solid, _ = fake_pair(9, rho=0.95)
    coupler = make_coupler(fluid, solid, ConstantRelaxation(1.0), NoPredictor(), max_iterations=5)
    with pytest.raises(CouplingNotConverged, match="not converged in 5 iterations") as info:
        run(coupler, fluid, solid, [0.1])
    assert info.value.report.iterations == 5
    assert f"{info.value.report.residual_norms[-1]:.3e}" in str(info.value)
    assert fluid.advances == 0


def test_last_report_is_a_frozen_record_of_the_last_step_converged_or_not():
    fluid, solid, _ = fake_pair(9, rho=0.5)
    coupler = make_coupler(fluid, solid, Aitken(), NoPredictor())
    assert coupler.last_report is None
    (report,) = run(coupler, fluid, solid, [0.1])
    last = coupler.last_report
    assert last.converged and last.step == 1 and last.dt == 0.1
    assert last.iterations == report.iterations > 1
    assert last.residual_norms == tuple(report.residual_norms)
    assert last.relative_residuals == tuple(report.relative_residuals)
    assert len(last.fluid_solve_seconds) == len(last.solid_solve_seconds) == last.iterations
    assert all(s >= 0.0 for s in last.fluid_solve_seconds + last.solid_solve_seconds)
    assert last.seconds >= sum(last.fluid_solve_seconds) + sum(last.solid_solve_seconds)
    with pytest.raises(dataclasses.FrozenInstanceError):
        last.iterations = 0
    coupler.max_iterations = 2  # the next step cannot converge: its record still appears
    with pytest.raises(CouplingNotConverged):
        run(coupler, fluid, solid, [0.1])
    failed = coupler.last_report
    assert not failed.converged and failed.step == 2 and failed.iterations == 2
    assert len(failed.residual_norms) == len(failed.fluid_solve_seconds) == 2


def test_nan_from_a_module_raises_divergence_at_once():
    fluid, solid, _ = fake_pair(6, rho=0.5)
    solve = fluid.solve
    calls = []

    def poisoned_solve():
        solve()
        calls.append(1)
        if len(calls) == 2:
            fluid.poison()

    fluid.solve = poisoned_solve
    coupler = make_coupler(fluid, solid, IQNILS(), NoPredictor())
    with pytest.raises(CouplingDivergence, match="non-finite interface residual at iteration 2"):
        run(coupler, fluid, solid, [0.1])
    assert fluid.advances == 0 and coupler.steps_accepted == 0


def test_failed_step_can_be_retried_without_restoring():
    # A step that stalls commits nothing: a retry with a different Δt starts from the same state.
    fluid, solid, _ = fake_pair(6, rho=0.9)
    coupler = make_coupler(fluid, solid, IQNILS(), NoPredictor(), max_iterations=2)
    with pytest.raises(CouplingNotConverged):
        run(coupler, fluid, solid, [0.1])
    coupler.max_iterations = 50
    (retried,) = run(coupler, fluid, solid, [0.05])
    fresh_fluid, fresh_solid, _ = fake_pair(6, rho=0.9)
    fresh = make_coupler(fresh_fluid, fresh_solid, IQNILS(), NoPredictor(), max_iterations=50)
    (reference,) = run(fresh, fresh_fluid, fresh_solid, [0.05])
    assert retried.residual_norms == reference.residual_norms
    assert np.array_equal(solid.velocity, fresh_solid.velocity)


def test_aitken_is_exact_after_one_secant_step_for_a_scalar_jacobian():
    # J = −μ I: the Aitken factor of iteration 2 is the exact 1/(1 + μ), so the third evaluation
    # sits on the fixed point (to round-off, far below rel_tol 1e-10).
    fluid, solid, _ = fake_pair(7, spectrum=np.full(7, 2.5))
    coupler = make_coupler(fluid, solid, Aitken(), NoPredictor())
    (report,) = run(coupler, fluid, solid, [0.1])
    assert report.converged and report.iterations == 3


def test_aitken_converges_where_plain_dirichlet_neumann_diverges():
    fluid, solid, _ = fake_pair(20, rho=3.0, symmetric=False)
    coupler = make_coupler(fluid, solid, Aitken(), NoPredictor(), rel_tol=1e-8)
    reports = run(coupler, fluid, solid, [0.1] * 3)
    assert all(r.converged and r.relative_residuals[-1] <= 1e-8 for r in reports)


@pytest.mark.parametrize("symmetric", [True, False])
def test_iqn_ils_solves_an_n_dimensional_linear_problem_in_n_plus_one_updates(symmetric):
    # IQN-ILS on a linear map is GMRES on (I − J): the first evaluation gives r_0, each further
    # one a column, and with n independent columns the least-squares update is exact. So the
    # (n+1)-th update lands on the fixed point and evaluation n + 2 (counted in `iterations`)
    # confirms it. The tolerance 1e-10 is far above the round-off of a 12-dof problem, far
    # below the residual one update earlier (~1e-8 here), so the count is sharp.
    n = 12
    fluid, solid, _ = fake_pair(n, rho=5.0, symmetric=symmetric, seed=1)
    coupler = make_coupler(fluid, solid, IQNILS(reuse_steps=0, filter_threshold=1e-10),
                           NoPredictor())
    reports = run(coupler, fluid, solid, [0.1] * 3)
    assert all(r.converged and r.iterations <= n + 2 for r in reports)
    # Constant relaxation at its optimal ω = 2/(2 + μ_max + μ_min) needs far more.
    fluid, solid, mu = fake_pair(n, rho=5.0, symmetric=symmetric, seed=1)
    omega = 2.0 / (2.0 + mu.real.max() + mu.real.min())
    relaxed = make_coupler(fluid, solid, ConstantRelaxation(omega), NoPredictor())
    assert run(relaxed, fluid, solid, [0.1])[0].iterations > 3 * n


def test_iqn_ils_reuse_of_past_steps_reduces_iterations():
    # Slowly changing steps: forcing and stiffness drift; the Jacobian of step n + 1 is close to
    # that of step n, so reused columns predict most of the update.
    def mean_iterations(reuse):
        fluid, solid, _ = fake_pair(30, rho=2.0, symmetric=False, drift=0.05, seed=4)
        coupler = make_coupler(fluid, solid, IQNILS(reuse_steps=reuse), LinearPredictor(),
                               rel_tol=1e-8)
        return np.mean([r.iterations for r in run(coupler, fluid, solid, [0.05] * 12)])

    without, with_reuse = mean_iterations(0), mean_iterations(8)
    assert with_reuse < 0.75 * without


def test_paper_contraction_converges_in_three_plain_iterations():
    # MODEL §12: contraction ≈ η/η_s ≈ 4e-4. From a zero guess, r_1 ≈ 4e-4 r_0 and
    # r_2 ≈ 1.6e-7 r_0 < 1e-6: three evaluations at most, with or without a predictor.
    for predictor in (NoPredictor(), LinearPredictor()):
        fluid, solid, _ = fake_pair(40, rho=4e-4, symmetric=False, seed=2)
        coupler = make_coupler(fluid, solid, ConstantRelaxation(1.0), predictor, abs_tol=1e-14,
                               rel_tol=1e-6)
        reports = run(coupler, fluid, solid, [0.05] * 6)
        assert all(r.converged and r.iterations <= 3 for r in reports)


def test_linear_predictor_is_exact_for_a_linear_trajectory_with_variable_dt():
    # No memory and forcing linear in t ⇒ the fixed point is linear in t. From the third step on
    # the Δt-aware extrapolation through two accepted values hits it; its error is the accepted
    # values' coupling error (≤ rel_tol = 1e-13) amplified by ≤ 1 + 2·max Δt ratio = 9, so the
    # first residual is ≤ ~1e-11 relative, against O(Δt) ≈ 1e-2 for the constant predictor.
    def first_residuals(predictor):
        fluid, solid, _ = fake_pair(8, rho=0.5, memory=0.0)
        g0, g1 = np.arange(8.0), np.linspace(-1.0, 1.0, 8)
        fluid.forcing = lambda t: g0 + g1 * t
        coupler = make_coupler(fluid, solid, ConstantRelaxation(1.0), predictor, rel_tol=1e-13)
        reports = run(coupler, fluid, solid, [0.1, 0.3, 0.05, 0.2, 0.01])
        return np.array([r.relative_residuals[0] for r in reports[2:]])

    assert np.all(first_residuals(LinearPredictor()) < 1e-11)
    assert np.all(first_residuals(ConstantPredictor()) > 1e-3)


def test_predictors_directly():
    v0, v1 = np.array([1.0, 2.0]), np.array([2.0, 0.0])
    linear = make_predictor("linear")
    linear.record(v0, None)
    assert np.array_equal(linear.predict(0.5), v0)
    linear.record(v1, 0.2)
    assert np.allclose(linear.predict(0.5), v1 + 2.5 * (v1 - v0))
    assert np.allclose(linear.predict(None), 2 * v1 - v0)
    constant, none = make_predictor("constant"), make_predictor("none")
    constant.record(v1, 0.1)
    none.record(v1, 0.1)
    assert np.array_equal(constant.predict(1.0), v1) and not none.predict(1.0).any()
    with pytest.raises(ValueError, match="unknown predictor"):
        make_predictor("quadratic")


@pytest.mark.parametrize("scheme", ["constant", "aitken", "iqn_ils"])
def test_save_restore_continues_identically(scheme):
    def build():
        fluid, solid, _ = fake_pair(11, rho=0.8, symmetric=False, drift=0.02, seed=5)
        cfg = Coupling(scheme=scheme, relaxation=0.9 if scheme == "constant" else 1.0,
                       abs_tolerance=1e-14, rel_tolerance=1e-9, max_iterations=100,
                       reuse_steps=3, predictor="linear")
        return fluid, solid, coupler_from_config(cfg, fluid, solid, WORLD)

    fluid, solid, coupler = build()
    run(coupler, fluid, solid, [0.1, 0.07, 0.12])
    saved = (coupler.save_state(), fluid.save_state(), solid.save_state())
    assert all(isinstance(v, np.ndarray) for v in saved[0].values())
    continued = run(coupler, fluid, solid, [0.1, 0.05, 0.1])
    end_velocity = solid.velocity.copy()

    fluid2, solid2, coupler2 = build()
    coupler2.restore_state(saved[0])
    fluid2.restore_state(saved[1])
    solid2.restore_state(saved[2])
    restarted = run(coupler2, fluid2, solid2, [0.1, 0.05, 0.1])
    assert [r.residual_norms for r in restarted] == [r.residual_norms for r in continued]
    assert np.array_equal(solid2.velocity, end_velocity)


@pytest.mark.parametrize("scheme", ["constant", "aitken", "iqn_ils"])
def test_split_interface_gives_the_serial_iterates(scheme):
    # The same problem on COMM_WORLD (dofs split over the ranks) and on COMM_SELF (all dofs here):
    # only the summation order of the reductions differs (~1e-16). Relaxation schemes propagate
    # that unamplified: iterates agree to 1e-13. IQN-ILS's least squares amplifies it by cond(V),
    # up to ~1/rel_tol since V holds residual differences from O(1) down to rel_tol, so where in
    # the ball ‖x − x*‖ ≲ rel_tol‖x‖ a step lands depends on round-off; two runs then differ by
    # ≤ 2 rel_tol per accepted value, and the linear predictor (factor 1 + 2·Δt ratio = 3) makes
    # that ≤ 6 rel_tol: the bound is 10 rel_tol, with identical iteration counts.
    def iterates(comm):
        fluid, solid, _ = fake_pair(13, rho=1.5, symmetric=False, comm=comm, seed=6)
        accelerator = {"constant": ConstantRelaxation(0.5), "aitken": Aitken(comm=comm),
                       "iqn_ils": IQNILS(reuse_steps=2, comm=comm)}[scheme]
        coupler = make_coupler(fluid, solid, accelerator, LinearPredictor(), comm=comm,
                               rel_tol=1e-9)
        reports = run(coupler, fluid, solid, [0.1] * 4)
        return [r.iterations for r in reports], np.array(
            [fluid.layout.gather(x) for x in fluid.inputs])

    split_counts, split = iterates(WORLD)
    serial_counts, serial = iterates(MPI.COMM_SELF)
    assert split_counts == serial_counts
    tolerance = 10 * 1e-9 if scheme == "iqn_ils" else 1e-13
    assert np.abs(split - serial).max() <= tolerance * np.abs(serial).max()


def test_filtered_qr_drops_dependent_columns_and_factorises_the_rest():
    rng = np.random.default_rng(8)
    n = 15
    full = rng.normal(size=(n, 4))
    dependent = 2.0 * full[:, 0] - full[:, 2] + 1e-6 * rng.normal(size=n)
    columns_full = [full[:, 0], full[:, 1], full[:, 2], dependent, full[:, 3]]
    layout, norm = Layout(n, WORLD), InterfaceNorm(WORLD)
    columns = [layout.local(c) for c in columns_full]
    q, r, kept = filtered_qr(columns, norm, threshold=1e-2)
    assert kept == [0, 1, 2, 4]
    q_full = np.column_stack([layout.gather(q[:, j]) for j in range(q.shape[1])])
    assert np.allclose(q_full.T @ q_full, np.eye(4), atol=1e-13)
    assert np.allclose(q_full @ r, np.column_stack([columns_full[i] for i in kept]), atol=1e-12)
    # The dependent column's independent part is ~1e-6 of its length: kept by a looser filter.
    assert filtered_qr(columns, norm, threshold=1e-8)[2] == [0, 1, 2, 3, 4]


def test_coupler_from_config_maps_every_field():
    fluid, solid, _ = fake_pair(4)
    cfg = Coupling(scheme="iqn_ils", relaxation=0.8, abs_tolerance=1e-9, rel_tolerance=1e-5,
                   max_iterations=17, reuse_steps=4, predictor="constant")
    coupler = coupler_from_config(cfg, fluid, solid, WORLD)
    assert isinstance(coupler.accelerator, IQNILS)
    assert (coupler.accelerator.omega0, coupler.accelerator.reuse_steps) == (0.8, 4)
    assert isinstance(coupler.predictor, ConstantPredictor)
    assert (coupler.abs_tol, coupler.rel_tol, coupler.max_iterations) == (1e-9, 1e-5, 17)
    aitken = coupler_from_config(Coupling(scheme="aitken", predictor="none"), fluid, solid)
    assert isinstance(aitken.accelerator, Aitken) and aitken.accelerator.omega0 == 1.0
    assert isinstance(aitken.predictor, NoPredictor)
    constant = coupler_from_config(Coupling(scheme="constant", relaxation=0.3), fluid, solid)
    assert isinstance(constant.accelerator, ConstantRelaxation)
    assert constant.accelerator.omega == 0.3


@pytest.mark.parametrize("accelerator", [Aitken, IQNILS])
def test_one_dof_interface_with_empty_ranks(accelerator):
    # n = 1: under mpiexec -n 2 one rank owns no interface dof. J = −2.5 is scalar, so both
    # schemes are exact after one secant/least-squares update: 3 evaluations.
    fluid, solid, _ = fake_pair(1, spectrum=[2.5])
    coupler = make_coupler(fluid, solid, accelerator(comm=WORLD), NoPredictor())
    reports = run(coupler, fluid, solid, [0.1, 0.1])
    assert [r.iterations for r in reports] == [3, 3]
    state = coupler.save_state()
    assert state["predictor.values"].shape[1] == fluid.layout.rows.size


def test_deferred_acceptance():
    fluid, solid, _ = fake_pair(5)
    coupler = make_coupler(fluid, solid, IQNILS(), LinearPredictor())
    fluid.dt = solid.dt = 0.1
    coupler.step(0.1, accept=False)
    assert fluid.advances == 0 and coupler.steps_accepted == 0
    coupler.accept()
    assert fluid.advances == 1 and coupler.steps_accepted == 1
    assert np.array_equal(coupler.interface_velocity, solid.velocity)
    with pytest.raises(RuntimeError, match="no converged coupling step"):
        coupler.accept()


def test_iqn_ils_keeps_the_columns_of_the_last_reuse_steps_including_the_converged_one():
    # Each step of k evaluations yields k − 1 differences (the last one recorded at convergence);
    # with reuse_steps = 1 only the last accepted step's columns survive acceptance. A 1e-12
    # filter drops nothing on this well-conditioned 10-dof problem.
    fluid, solid, _ = fake_pair(10, rho=0.8, symmetric=False, seed=9)
    accelerator = IQNILS(reuse_steps=1, filter_threshold=1e-12)
    coupler = make_coupler(fluid, solid, accelerator, LinearPredictor(), rel_tol=1e-6)
    for _ in range(3):
        (report,) = run(coupler, fluid, solid, [0.1])
        assert accelerator.n_columns == report.iterations - 1
        assert coupler.save_state()["accelerator.age"].tolist() == [1] * accelerator.n_columns


def test_long_residual_history_is_abbreviated_in_messages():
    fluid, solid, _ = fake_pair(6, rho=0.97)
    coupler = make_coupler(fluid, solid, ConstantRelaxation(1.0), NoPredictor(),
                           max_iterations=60)
    with pytest.raises(CouplingNotConverged) as info:
        run(coupler, fluid, solid, [0.1])
    message, norms = str(info.value), info.value.report.residual_norms
    assert "(49 more)" in message and f"{norms[0]:.3e}" in message
    assert f"{norms[-1]:.3e}" in message and len(message) < 400


def test_scene_coupling_section_reaches_the_accelerator():
    from soft_wetting.config import load_scene
    from soft_wetting.coupling.dirichlet_neumann import coupler_from_config

    for flag in (True, False):
        cfg = load_scene(overrides=[f"coupling.quasi_newton_first_iteration={str(flag).lower()}",
                                    "coupling.reuse_steps=3"]).coupling
        coupler = coupler_from_config(cfg, None, None)
        assert coupler.accelerator.quasi_newton_first_iteration is flag
        assert coupler.accelerator.reuse_steps == 3
