"""Load the dolfinx/PETSc stack in the right order.

The PyPI wheel `dolfinx-solver-real` must be imported before petsc4py and dolfinx (it loads MPI and
sets library paths); Debian's or conda-forge's dolfinx has no such module and needs nothing.
PETSc is initialised without the command line (pytest's or python's arguments are not PETSc's);
the CLI hands the flags it does not know to `add_petsc_options`, and every solver builds its KSP
with `make_ksp` (the one rule of option precedence). Every module that touches PETSc imports this
one first.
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

_WRITTEN_BY_MAKE_KSP: set[str] = set()  # database entries `make_ksp` wrote (not the user's)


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
        _WRITTEN_BY_MAKE_KSP.discard(key)  # the user's from now on
        i += 1


def make_ksp(comm, prefix: str, defaults: dict, scene_options: dict | None = None,
             operator: PETSc.Mat | None = None) -> PETSc.KSP:
    """A KSP under `prefix`, configured by the project's one precedence rule.

    The rule: the module's `defaults` < the scene's options (``[petsc.<module>]``) < PETSc flags
    on the command line. The first two are written into the options database under the prefix
    unless the user put the entry there (command-line flags reach the database through
    `add_petsc_options` before any solver is built); an entry an earlier solver wrote is not the
    user's and is overwritten, so two solvers with one prefix in one process each get their own
    scene's options. `setFromOptions` then reads the database, so a flag the scene does not
    mention (`-sw_fluid_ksp_monitor`) acts too.
    """
    opts = PETSc.Options()
    for key, value in {**defaults, **(scene_options or {})}.items():
        full = prefix + key
        if opts.hasName(full) and full not in _WRITTEN_BY_MAKE_KSP:
            continue  # the user's
        opts[full] = value
        _WRITTEN_BY_MAKE_KSP.add(full)
    ksp = PETSc.KSP().create(comm)
    ksp.setOptionsPrefix(prefix)
    if operator is not None:
        ksp.setOperators(operator)
    ksp.setFromOptions()
    return ksp


def _is_flag(token: str) -> bool:
    if not token.startswith("-"):
        return False
    try:  # a negative number is a value, not a flag
        float(token)
        return False
    except ValueError:
        return True


__all__ = ["PETSc", "add_petsc_options", "make_ksp"]
