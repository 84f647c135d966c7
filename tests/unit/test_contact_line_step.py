"""Steps that follow the contact line (MODEL §13): the rule, and the time loop that obeys it."""

import csv
import math

import pytest

from soft_wetting.config import load_scene
from soft_wetting.fluid.timestep import CONTACT_LINE_SPEED_FLOOR, contact_line_step_limit
from soft_wetting.io.rundir import RunDirectory
from soft_wetting.io.timeloop import run_time_loop
from soft_wetting.testing.fakes import CreepStepper, StickSlipStepper


def test_the_limit_is_c1_min_eps_h_over_the_larger_speed():
    # lab frame: both speeds are v_cl; the cell (0.1) is finer than ε (0.125)
    assert contact_line_step_limit(2.0, 2.0, 0.125, 0.1, 0.1) == pytest.approx(0.005, rel=1e-15)
    # ε finer than the cell
    assert contact_line_step_limit(2.0, 2.0, 0.05, 0.1, 0.1) == pytest.approx(0.0025, rel=1e-15)
    # two different speeds: the larger one binds
    assert contact_line_step_limit(0.1, 1.0, 0.125, 0.1, 0.1) == pytest.approx(0.01, rel=1e-15)
    # the contact line at rest in the lab, the frame at 0.9: the mesh speed −0.9 binds
    assert contact_line_step_limit(-0.9, 0.0, 0.125, 0.1, 0.1) == pytest.approx(0.01 / 0.9)


@pytest.mark.parametrize("speeds, c1", [
    ((math.nan, math.nan), 0.1),  # no v_cl yet (fewer than two states)
    ((0.5 * CONTACT_LINE_SPEED_FLOOR, 0.0), 0.1),  # at rest
    ((2.0, 2.0), 0.0),  # the rule off
])
def test_no_bound_without_a_speed_or_with_the_rule_off(speeds, c1):
    assert contact_line_step_limit(*speeds, 0.125, 0.1, c1) == math.inf


def test_a_nan_speed_leaves_the_other_one_in_charge():
    assert contact_line_step_limit(math.nan, 2.0, 0.125, 0.1, 0.1) == pytest.approx(0.005)


def scene(*extra):
    return load_scene(overrides=["output.checkpoint_every=0", "output.fields_every=0",
                                 "time.end_time_over_tau=2", "time.dt_over_tau=0.01",
                                 "time.dt_max_over_tau=0.2", *extra])


def rows(rd):
    with open(rd.path / "metrics.csv") as fh:
        return list(csv.DictReader(fh))


def test_stick_phases_take_long_steps_and_slip_phases_short_ones(mpi_tmp_path, comm):
    """v_cl alternates 0.01 (stick) and 2 (slip) every 0.5τ; every step is easy, so only
    dt_max and the contact-line bound c1·h/v = 0.1·0.1/2 = 0.005τ hold the step back."""
    sc = scene()
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path)
    toy = StickSlipStepper(c1=0.1)
    run_time_loop(toy, sc, rd, comm)
    rd.close()
    got = rows(rd)
    t = [float(r["t_over_tau"]) - float(r["dt_over_tau"]) for r in got]  # each step's start
    dt = [float(r["dt_over_tau"]) for r in got]
    limit = [float(r["contact_line_dt_limit"]) for r in got]
    slip_limit = 0.1 * 0.1 / 2.0
    for k in range(len(got) - 1):
        assert dt[k + 1] <= limit[k] * (1 + 1e-12)  # the loop never proposes more
    slip = [k for k in range(1, len(got) - 1)  # the last step is cut to the end time
            if toy.speed(t[k - 1]) == 2.0 == toy.speed(t[k])]
    # in a slip phase, from its second step on, the step is the bound itself
    assert slip and all(dt[k] == pytest.approx(slip_limit, rel=1e-12) for k in slip)
    # in a stick phase the step grows to dt_max (the stick bound 1τ is above it)
    stick = [dt[k] for k in range(len(got)) if toy.speed(t[k]) == 0.01]
    assert max(stick) == pytest.approx(0.2, rel=1e-12)
    assert sum(stick) / len(stick) > 5 * slip_limit  # growing from 0.01τ and from 0.005τ
    # entering a slip phase the step drops to the bound at once, not by 1/1.5 per step
    entering = [k for k in range(1, len(got) - 1)
                if toy.speed(t[k - 1]) == 0.01 and toy.speed(t[k]) == 2.0]
    assert len(entering) == 2
    for k in entering:
        assert dt[k + 1] == pytest.approx(slip_limit, rel=1e-12)
        assert slip_limit < dt[k] / 1.5


def test_without_the_rule_the_steps_are_the_old_ones(mpi_tmp_path, comm):
    """c1 = 0 (inf bound) gives bit-identical steps to a stepper that sets no bound at all."""
    sc = scene("time.end_time_over_tau=1")
    dts = []
    for name, toy in (("off", StickSlipStepper(c1=0.0)), ("plain", CreepStepper())):
        rd = RunDirectory.create(sc, comm, root=mpi_tmp_path / name)
        run_time_loop(toy, sc, rd, comm)
        rd.close()
        dts.append([r["dt_over_tau"] for r in rows(rd)])
    assert dts[0] == dts[1] and len(dts[0]) > 3


def test_the_key_is_range_checked():
    from soft_wetting.errors import SceneError

    with pytest.raises(SceneError, match=r"time.contact_line_step = 1.5 is out of range: "
                                         r"allowed \[0, 1\]"):
        load_scene(overrides=["time.contact_line_step=1.5"])
