"""The fluid step that reuses an older step's LU across steps (`soft_wetting.factor_reuse`):
the same answer as fresh factors to the linear tolerance, and the refactorisation triggers."""

from __future__ import annotations

import numpy as np
import pytest

from soft_wetting.config import load_scene
from soft_wetting.factor_reuse import FactorisationSettings, FactorReuse
from soft_wetting.fluid.scene import factorisation_from_scene
from soft_wetting.testing import fluid_cases

# the rigid-tube meniscus at the paper's ratios on a coarse graded mesh (2 073 dofs), V̄ = 1
R, L, ZM, EPS, ETA, DT = 4.0, 8.0, 3.0, 0.125, 3.3e-4, 0.01


def meniscus(comm, **settings):
    factorisation = FactorisationSettings(**settings) if settings else None
    return fluid_cases.meniscus_in_tube(comm, R, L, ZM, 4, 40, EPS, ETA, "linearised", DT,
                                        factorisation=factorisation)


def step(solver, dt=DT):
    """One accepted step; (factorisations it made, its Krylov iterations)."""
    before = solver.factorisations
    solver.solve(dt)
    solver.advance()
    return solver.factorisations - before, solver.krylov_iterations


def test_reuse_gives_the_fresh_answer_to_the_linear_tolerance(comm):
    """Ten steps with one factorisation equal ten fresh ones: measured 1.8e-9 relative (2-norm
    of the whole state, rtol 1e-10: the system amplifies the residual ≈ 20×) on 1 rank; the
    tolerance is 3× that."""
    fresh, reused = meniscus(comm), meniscus(comm, mode="reuse")
    fresh_steps = [step(fresh) for _ in range(10)]
    reused_steps = [step(reused) for _ in range(10)]
    assert fresh_steps == [(1, 1)] * 10  # preonly: one factorisation and one "iteration" a step
    assert reused.factorisations == 1 and reused.krylov_iterations > 1
    assert reused.krylov_iterations_total == sum(its for _, its in reused_steps)
    diff = reused.x.x.petsc_vec.copy()
    diff.axpy(-1.0, fresh.x.x.petsc_vec)
    assert diff.norm() < 6e-9 * fresh.x.x.petsc_vec.norm()
    for s in (fresh, reused):
        s.destroy()


def test_a_solve_past_the_krylov_bound_refactorises_the_next_step(comm):
    """Steps with old factors need 8-13 iterations here, more as the factors age (measured):
    with the bound at 10 a step past it makes the next one factorise afresh, and a step with
    its own fresh factors converges in one FGMRES iteration."""
    solver = meniscus(comm, mode="reuse", max_krylov=10)
    history = [step(solver) for _ in range(8)]
    for (_, its_before), (made, its) in zip(history, history[1:], strict=False):
        assert made == int(its_before > 10)
        assert (its == 1) == bool(made)
    assert sum(made for made, _ in history) >= 3
    solver.destroy()


def test_a_dt_change_beyond_the_ratio_and_a_restore_refactorise_a_mesh_move_does_not(comm):
    solver = meniscus(comm, mode="reuse", max_krylov=100, dt_ratio=2.0)
    assert step(solver)[0] == 1  # the first matrix: nothing to reuse
    assert step(solver, 1.5 * DT)[0] == 0  # within the ratio of the factorised Δt
    assert step(solver, 0.9 * DT)[0] == 0
    made, its = step(solver, 2.5 * DT)
    assert (made, its) == (1, 1)
    # the coupled run moves the mesh every step: the old factors stay
    solver.set_geometry(solver.mesh.geometry.x[:, :2].copy(), 2.5 * DT)
    assert step(solver, 2.5 * DT)[0] == 0
    state = solver.save_state()
    assert step(solver, 2.5 * DT)[0] == 0
    solver.restore_state(state)  # a restart: the factors are of another trajectory
    assert step(solver, 2.5 * DT) == (1, 1)
    solver.destroy()


def test_a_failed_solve_with_old_factors_is_redone_with_fresh_ones(comm):
    """With the bound at 2 FGMRES gives up after 6 iterations (GIVE_UP_FACTOR): the step's
    solve is repeated at once with the matrix's own factors, and its answer is the fresh one
    (same tolerance argument as the first test)."""
    fresh, solver = meniscus(comm), meniscus(comm, mode="reuse", max_krylov=2)
    assert step(solver) == (1, 1)
    step(fresh)
    made, its = step(solver)
    assert (made, its) == (1, 1)  # failed after 6 old-factor iterations, then one fresh one
    assert solver.krylov_iterations_total == 1 + 6 + 1
    step(fresh)
    diff = solver.x.x.petsc_vec.copy()
    diff.axpy(-1.0, fresh.x.x.petsc_vec)
    assert diff.norm() < 6e-9 * fresh.x.x.petsc_vec.norm()
    for s in (fresh, solver):
        s.destroy()


def test_the_rules_alone():
    """`FactorReuse` without PETSc: fresh mode factorises every matrix; reuse keeps factors
    until a trigger fires."""
    fresh = FactorReuse()
    assert [fresh.refactor_for(0.1) for _ in range(3)] == [True] * 3
    rules = FactorReuse(FactorisationSettings(mode="reuse", max_krylov=5, dt_ratio=1.5))
    assert rules.refactor_for(0.1) and not rules.refactor_for(0.1)
    assert rules.factors_current is False
    rules.solved(5)
    assert not rules.refactor_for(0.149)  # 1.49 ≤ 1.5
    rules.solved(6)  # past the bound
    assert rules.refactor_for(0.1) and rules.factors_current
    assert not rules.refactor_for(1.0 / 15.0)  # exactly the ratio: not "more than"
    assert rules.refactor_for(0.0666)
    rules.invalidate()
    assert rules.refactor_for(0.0666)
    assert (rules.factorisations, rules.total_krylov, rules.last_krylov) == (4, 11, 6)
    with pytest.raises(ValueError, match="fresh, reuse"):
        FactorisationSettings(mode="sometimes")


def test_the_scene_keys_reach_the_fluid_settings():
    scene = load_scene(overrides=["solver.fluid_factorisation=reuse",
                                  "solver.fluid_refactor_krylov=7",
                                  "solver.fluid_refactor_dt_ratio=1.25",
                                  "solver.fluid_krylov_rtol=1e-9"])
    assert factorisation_from_scene(scene) == FactorisationSettings("reuse", 7, 1.25, 1e-9)
    assert factorisation_from_scene(load_scene()).mode == "fresh"
    options = factorisation_from_scene(scene).petsc_defaults()
    assert (options["ksp_type"], options["ksp_max_it"], options["ksp_rtol"]) == ("fgmres", 21,
                                                                                 1e-9)
    assert np.isclose(FactorisationSettings().rtol, 1e-10)
