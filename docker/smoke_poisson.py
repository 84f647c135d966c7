"""Container smoke test: a P2 Poisson solve with a known solution, run serially and on N ranks.

u = 1 + x^2 + 2 y^2 is quadratic, so P2 reproduces it up to the linear solver (direct LU) and
round-off; the L2 error must be below 1e-8 on any mesh. `--ranks N` also checks that mpirun really
started one N-rank job (a launcher from a different MPI than mpi4py's starts N size-1 jobs).
"""

import argparse
import sys

import soft_wetting._petsc  # noqa: F401  (loads MPI/PETSc in the right order)

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from mpi4py import MPI


def solve_poisson(n: int) -> float:
    """Return the L2 error of a P2 solve of -Δu = f on an n×n unit square with exact u."""
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, n, n)
    space = dolfinx.fem.functionspace(mesh, ("Lagrange", 2))
    x = ufl.SpatialCoordinate(mesh)
    exact = 1 + x[0] ** 2 + 2 * x[1] ** 2
    u_exact = dolfinx.fem.Function(space)
    u_exact.interpolate(lambda p: 1 + p[0] ** 2 + 2 * p[1] ** 2)
    mesh.topology.create_connectivity(mesh.topology.dim - 1, mesh.topology.dim)
    boundary = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    dofs = dolfinx.fem.locate_dofs_topological(space, mesh.topology.dim - 1, boundary)
    bc = dolfinx.fem.dirichletbc(u_exact, dofs)
    u, v = ufl.TrialFunction(space), ufl.TestFunction(space)
    a = ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx
    rhs = -ufl.div(ufl.grad(exact)) * v * ufl.dx
    problem = dolfinx.fem.petsc.LinearProblem(
        a,
        rhs,
        bcs=[bc],
        petsc_options={"ksp_type": "preonly", "pc_type": "lu"},
        petsc_options_prefix="smoke_",
    )
    uh = problem.solve()
    if isinstance(uh, tuple):
        uh = uh[0]
    local = dolfinx.fem.assemble_scalar(dolfinx.fem.form((uh - exact) ** 2 * ufl.dx))
    return float(np.sqrt(mesh.comm.allreduce(local, op=MPI.SUM)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ranks", type=int, default=1, help="expected MPI world size")
    parser.add_argument("--n", type=int, default=32, help="cells per side")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    error = solve_poisson(args.n)
    ok = comm.size == args.ranks and error < 1e-8
    if comm.rank == 0:
        sys.stdout.write(
            f"poisson P2 {args.n}x{args.n}: ranks {comm.size} (expected {args.ranks}), "
            f"L2 error {error:.2e}, dolfinx {dolfinx.__version__}: {'OK' if ok else 'FAILED'}\n"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
