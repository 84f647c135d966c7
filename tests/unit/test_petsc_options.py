"""The one rule of PETSc option precedence (`soft_wetting._petsc.make_ksp`): the module's
defaults < the scene's options < command-line flags, and an entry an earlier solver wrote is not
the user's."""

from soft_wetting._petsc import PETSc, add_petsc_options, make_ksp

import pytest

DEFAULTS = {"ksp_type": "preonly", "pc_type": "lu"}


@pytest.fixture
def prefix():
    name = "sw_test_rule_"
    yield name
    opts = PETSc.Options()
    for key in ("ksp_type", "pc_type"):
        if opts.hasName(name + key):
            opts.delValue(name + key)


def test_scene_over_defaults_and_command_line_over_both(prefix):
    add_petsc_options([f"-{prefix}pc_type", "jacobi"])
    ksp = make_ksp(PETSc.COMM_SELF, prefix, DEFAULTS, {"ksp_type": "cg", "pc_type": "none"})
    assert ksp.getType() == "cg"  # the scene's over the default preonly
    assert ksp.getPC().getType() == "jacobi"  # the command line's over the scene's none
    ksp.destroy()
    ksp = make_ksp(PETSc.COMM_SELF, prefix, DEFAULTS)
    assert ksp.getType() == "preonly"  # no scene entry: the default, not the last scene's
    ksp.destroy()


def test_an_earlier_solvers_scene_options_are_not_the_users(prefix):
    make_ksp(PETSc.COMM_SELF, prefix, DEFAULTS, {"ksp_type": "cg"}).destroy()
    ksp = make_ksp(PETSc.COMM_SELF, prefix, DEFAULTS, {"ksp_type": "gmres"})
    assert ksp.getType() == "gmres"
    assert ksp.getPC().getType() == "lu"
    ksp.destroy()
