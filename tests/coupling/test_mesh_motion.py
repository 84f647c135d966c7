"""ALE mesh motion: the wall follows the solid, the axis stays, linear fields are exact,
and a step that would invert a cell is refused with a clear error."""

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI

from soft_wetting.coupling.mesh_motion import HarmonicMeshMotion
from soft_wetting.errors import SolverError

R, L = 2.0, 6.0
AXIS, WALL, INLET, OUTLET = 1, 2, 3, 4


def tube_mesh(n=12, diagonal=mesh.DiagonalType.right):
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [[0, 0], [R, L]], [n, 3 * n],
                                diagonal=diagonal)
    fdim = 1
    markers = [(AXIS, lambda x: np.isclose(x[0], 0)), (WALL, lambda x: np.isclose(x[0], R)),
               (INLET, lambda x: np.isclose(x[1], 0)), (OUTLET, lambda x: np.isclose(x[1], L))]
    idx, val = [], []
    for tag, where in markers:
        f = mesh.locate_entities_boundary(msh, fdim, where)
        idx.append(f)
        val.append(np.full(len(f), tag, dtype=np.int32))
    idx, val = np.concatenate(idx), np.concatenate(val)
    order = np.argsort(idx)
    return msh, mesh.meshtags(msh, fdim, idx[order], val[order])


def test_linear_field_is_reproduced_and_velocity_is_the_difference():
    msh, tags = tube_mesh()
    mm = HarmonicMeshMotion(msh, tags, wall_tags=[WALL], axis_tags=[AXIS])
    c = 0.05
    # m = (c r, 0) is harmonic, vanishes radially on the axis and has zero normal derivative at
    # the ends; all cells have the same area, so k is uniform and P1 reproduces it to round-off.
    mm.extend(lambda x: np.stack([c * x[0], 0 * x[0]]))
    x_ref = mm.x_ref.copy()
    r_dofs = mm.V.tabulate_dof_coordinates()[:, 0]  # reference positions, before the move
    mm.move(dt=0.5)
    moved = msh.geometry.x
    assert np.abs(moved[:, 0] - (1 + c) * x_ref[:, 0]).max() < 1e-12
    assert np.abs(moved[:, 1] - x_ref[:, 1]).max() < 1e-12
    assert np.abs(mm.w.x.array.reshape(-1, 2)[:, 0] - 2 * c * r_dofs).max() < 1e-12
    # a second, smaller step: velocity is the increment over dt, not the total
    mm.extend(lambda x: np.stack([0.5 * c * x[0], 0 * x[0]]))
    mm.move(dt=0.5)
    assert np.abs(mm.w.x.array.reshape(-1, 2)[:, 0] + c * r_dofs).max() < 1e-12


def test_ridge_bump_moves_the_wall_keeps_axis_and_ends():
    msh, tags = tube_mesh()
    mm = HarmonicMeshMotion(msh, tags, wall_tags=[WALL], axis_tags=[AXIS],
                            end_tags=[INLET, OUTLET])
    bump = lambda x: np.stack([-0.3 * np.exp(-((x[1] - L / 2) ** 2)), 0 * x[0]])  # noqa: E731
    mm.extend(bump)
    mm.move(dt=1.0)
    x, xr = msh.geometry.x, mm.x_ref
    on_wall = np.isclose(xr[:, 0], R)
    on_axis = np.isclose(xr[:, 0], 0)
    ends = np.isclose(xr[:, 1], 0) | np.isclose(xr[:, 1], L)
    assert np.allclose(x[on_wall, 0], R - 0.3 * np.exp(-((xr[on_wall, 1] - L / 2) ** 2)))
    assert np.allclose(x[on_axis, 0], 0.0)
    assert np.allclose(x[ends, 1], xr[ends, 1])
    # interior nodes move inward, less than the wall does
    inner = ~on_wall & ~on_axis
    disp = x[inner, 0] - xr[inner, 0]
    assert disp.max() <= 1e-14 and disp.min() >= -0.3
    assert mm.candidate_quality() > 0.5


def test_inverting_step_is_refused_and_mesh_untouched():
    msh, tags = tube_mesh(n=6)
    mm = HarmonicMeshMotion(msh, tags, wall_tags=[WALL], axis_tags=[AXIS])
    before = msh.geometry.x.copy()
    mm.extend(lambda x: np.stack([-2.5 * np.exp(-((x[1] - L / 2) ** 2) * 4), 0 * x[0]]))
    with pytest.raises(SolverError, match="crush a fluid cell"):
        mm.move(dt=1.0)
    assert np.array_equal(msh.geometry.x, before)


def test_wall_values_array_matches_callable():
    msh, tags = tube_mesh(n=6)
    mm = HarmonicMeshMotion(msh, tags, wall_tags=[WALL], axis_tags=[AXIS])
    f = lambda x: np.stack([-0.1 * np.sin(x[1]), 0.05 * x[1] / L])  # noqa: E731
    a = mm.extend(f).x.array.copy()
    xy = mm.wall_coordinates()
    b = mm.extend(np.stack(f(xy.T), axis=1)).x.array
    assert np.abs(a - b).max() < 1e-13
    assert np.abs(a).max() > 0.05  # not trivially zero
