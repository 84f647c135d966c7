"""Interface transfer: exact for conforming dofs, force-conserving and P2-exact otherwise."""

import numpy as np
import pytest

from soft_wetting.coupling.transfer import LineInterfaceTransfer, interpolation_matrix


def p2_dofs(n_elems, length=10.0, grading=0.0):
    """Vertex and midpoint coordinates of a graded P2 trace, in a shuffled (dof-like) order."""
    t = np.linspace(0, 1, n_elems + 1)
    v = length * (t + grading * np.sin(np.pi * t) / np.pi)
    mids = 0.5 * (v[:-1] + v[1:])
    s = np.concatenate([v, mids])
    return np.random.default_rng(n_elems).permutation(s)


def owned_part(s, comm):
    """Split the interface dofs among ranks in contiguous chunks (as a partitioner would)."""
    chunks = np.array_split(np.arange(len(s)), comm.size)
    return s[chunks[comm.rank]]


def test_conforming_interface_is_a_permutation(comm):
    s = p2_dofs(40, grading=0.5)
    solid = owned_part(s, comm)
    fluid = owned_part(np.random.default_rng(7).permutation(s), comm)
    tr = LineInterfaceTransfer(solid, fluid, 2, comm)
    assert tr.is_permutation
    vel = np.stack([np.sin(solid), solid**2], axis=1)
    got = tr.values_to_fluid(vel)
    assert np.allclose(got, np.stack([np.sin(fluid), fluid**2], axis=1), atol=1e-13)


def test_nonmatching_quadratic_is_exact_and_force_is_conserved(comm):
    solid_all = p2_dofs(30, grading=0.3)
    fluid_all = p2_dofs(47, grading=-0.2)
    solid, fluid = owned_part(solid_all, comm), owned_part(fluid_all, comm)
    tr = LineInterfaceTransfer(solid, fluid, 2, comm)
    assert not tr.is_permutation
    # a quadratic is reproduced exactly by the P2 trace: error at round-off
    quad = lambda s: np.stack([1 + 2 * s - 0.1 * s**2, -s], axis=1)  # noqa: E731
    assert np.abs(tr.values_to_fluid(quad(solid)) - quad(fluid)).max() < 1e-11
    # forces: any nodal force distribution keeps its total (partition of unity)
    rng = np.random.default_rng(comm.rank)
    f = rng.normal(size=(len(fluid), 2))
    g = tr.forces_to_solid(f)
    total_f = comm.allreduce(f.sum(axis=0))
    total_g = comm.allreduce(g.sum(axis=0))
    assert np.allclose(total_f, total_g, rtol=1e-13, atol=1e-12)
    # and virtual work: u_s · Pᵀ f = (P u_s) · f
    u = rng.normal(size=(len(solid), 2))
    w_s = comm.allreduce(float(np.sum(u * g)))
    w_f = comm.allreduce(float(np.sum(tr.values_to_fluid(u) * f)))
    assert w_s == pytest.approx(w_f, rel=1e-12)


@pytest.mark.serial
def test_interpolation_rejects_targets_outside_and_broken_traces():
    s = p2_dofs(4)
    with pytest.raises(ValueError, match="not inside"):
        interpolation_matrix(s, 2, np.array([-1.0]))
    with pytest.raises(ValueError, match="odd number"):
        interpolation_matrix(s[:-1], 2, np.array([1.0]))
    broken = np.array([0.0, 0.2, 1.0])  # 0.2 is no midpoint of [0, 1]
    with pytest.raises(ValueError, match="vertex/midpoint"):
        interpolation_matrix(broken, 2, np.array([0.5]))


def test_solid_seen_from_fluid_wraps_flat_arrays(comm):
    from soft_wetting.coupling.transfer import SolidSeenFromFluid

    solid_s = owned_part(p2_dofs(10), comm)
    fluid_s = owned_part(p2_dofs(13), comm)

    class LinearSolid:  # velocity = 0.5 × force, per dof
        def read(self, f):
            self.f = f

        def solve(self):
            self.v = 0.5 * self.f

        def wall_velocity(self):
            return self.v

    solid = LinearSolid()
    wrapped = SolidSeenFromFluid(solid, LineInterfaceTransfer(solid_s, fluid_s, 2, comm))
    forces = np.tile([1.0, -2.0], len(fluid_s))  # flat, dof-major
    wrapped.read(forces)
    wrapped.solve()
    assert solid.f.shape == (2 * len(solid_s),)
    total = comm.allreduce(solid.f.reshape(-1, 2).sum(axis=0))
    n_fluid = comm.allreduce(len(fluid_s))
    assert np.allclose(total, [n_fluid, -2.0 * n_fluid])
    assert wrapped.write().shape == (2 * len(fluid_s),)
