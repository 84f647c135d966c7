"""The command line: lazy imports, PETSc flag pass-through, only working commands listed."""

import subprocess
import sys

import pytest

from soft_wetting.cli import main


@pytest.mark.serial
def test_validate_does_not_import_dolfinx():
    code = ("import sys; from soft_wetting.cli import main; rc = main(['validate']); "
            "assert rc == 0; assert 'dolfinx' not in sys.modules and 'petsc4py' not in sys.modules")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.serial
def test_python_dash_m_is_the_same_command():
    done = subprocess.run([sys.executable, "-m", "soft_wetting", "--version"],
                          capture_output=True, text=True)
    assert done.returncode == 0 and "soft_wetting" in done.stdout


def test_every_command_in_the_help_works_and_no_other_is_advertised(capsys):
    """A command appears in --help when it works: `post` (regimes) comes with the stick-slip
    issue, so it is neither listed nor accepted."""
    with pytest.raises(SystemExit):
        main(["--help"])
    listed = capsys.readouterr().out
    for command in ("run", "validate", "mesh", "analyse", "analytic", "sweep", "info"):
        assert command in listed
    assert "post" not in listed
    with pytest.raises(SystemExit) as exit_:
        main(["post"])
    assert exit_.value.code == 2  # argparse: invalid choice


def test_petsc_flags_reach_the_options_database():
    from soft_wetting._petsc import PETSc

    assert main(["validate", "-sw_test_ksp_type", "cg", "-sw_test_flag"]) == 0
    opts = PETSc.Options()
    assert opts.getString("sw_test_ksp_type") == "cg"
    assert opts.hasName("sw_test_flag")
    opts.delValue("sw_test_ksp_type")
    opts.delValue("sw_test_flag")
    assert not opts.hasName("sw_test_flag")


def test_info_names_solver_packages(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "dolfinx: 0.11" in out
    assert "mumps" in out.split("present:")[1].split("\n")[0]


def test_split_petsc_flags_from_our_arguments():
    from soft_wetting.cli import split_petsc_flags

    ours, petsc = split_petsc_flags(["run", "-log_view", "s.toml", "--set", "a.b=1",
                                     "-sw_solid_ksp_rtol", "1e-8", "-x_shift", "-2", "-v"])
    assert ours == ["run", "s.toml", "--set", "a.b=1", "-v"]
    assert petsc == ["-log_view", "-sw_solid_ksp_rtol", "1e-8", "-x_shift", "-2"]
