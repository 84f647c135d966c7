"""Load the dolfinx/PETSc stack in the right order.

The PyPI wheel `dolfinx-solver-real` must be imported before petsc4py and dolfinx (it loads MPI and
sets library paths); Debian's or conda-forge's dolfinx has no such module and needs nothing.
PETSc is initialised without the command line (pytest's or python's arguments are not PETSc's);
the CLI hands the flags it does not know to `add_petsc_options`. Every module that touches PETSc
imports this one first.
"""

import sys

try:  # the PyPI wheel
    import dolfinx_solver  # noqa: F401
except ImportError:  # Debian / conda-forge builds
    pass

import petsc4py

if "petsc4py.PETSc" not in sys.modules:
    petsc4py.init(["soft_wetting"])

from petsc4py import PETSc  # noqa: E402


def add_petsc_options(flags: list[str]) -> None:
    """Put command-line PETSc flags (`-sw_solid_ksp_type cg -ksp_view` ...) into the database."""
    opts = PETSc.Options()
    i = 0
    while i < len(flags):
        key = flags[i].lstrip("-")
        value = None
        if i + 1 < len(flags) and not _is_flag(flags[i + 1]):
            value = flags[i + 1]
            i += 1
        opts[key] = value if value is not None else ""
        i += 1


def _is_flag(token: str) -> bool:
    if not token.startswith("-"):
        return False
    try:  # a negative number is a value, not a flag
        float(token)
        return False
    except ValueError:
        return True


__all__ = ["PETSc", "add_petsc_options"]
