"""Fidelity presets: named sets of the numerical controls, so a user picks a run by its price.

A preset fills the mesh sizes (contact line, meniscus, wall), the Δt rule (the contact-line step
factor c1 of `time.contact_line_step` and the largest step) and the coupling tolerances, but only
the keys the scene does not set itself: defaults < preset < scene file < sweep < `--set`. The
physics (ε, the materials, the speed) is never touched; the fine cell sizes are capped at a
fraction of the scene's ε, so a preset stays valid at any ε (the phase-field profile keeps the
same number of cells across it). The time integrator is the preset's (`time.scheme`) except with
fluid inertia, which BDF2 is not built for: there the preset keeps backward Euler. The |Δc|
target of the fluid's step controller is one constant for every preset
(`soft_wetting.fluid.timestep.PHASE_CHANGE`).

What each preset costs and how far it is from a finer run is measured, not claimed here: the
rows of `fidelity_measured.csv` beside this module, each with the command that produced it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from soft_wetting.errors import SceneError

NONE = "none"
MEASURED_CSV = Path(__file__).with_name("fidelity_measured.csv")


@dataclass(frozen=True, slots=True)
class Preset:
    """One named set of numerical controls; sizes in ℓ, the fine ones at most `eps_cap`·ε."""

    name: str
    doc: str
    contact_line_size: float
    interface_size: float
    wall_size: float
    eps_cap: float
    contact_line_step: float
    dt_max: float
    rel_tolerance: float
    abs_tolerance: float
    scheme: str

    def values(self, eps_over_ell: float, inertia: bool = False) -> dict[str, Any]:
        """The scene keys this preset sets (dotted), at the scene's ε/ℓ and for a fluid with or
        without inertia."""
        cap = self.eps_cap * eps_over_ell if eps_over_ell > 0 else math.inf
        return {
            "time.scheme": "backward_euler" if inertia else self.scheme,
            "mesh.contact_line_size_over_ell": min(self.contact_line_size, cap),
            "mesh.interface_size_over_ell": min(self.interface_size, cap),
            "mesh.wall_size_over_ell": self.wall_size,
            "time.contact_line_step": self.contact_line_step,
            "time.dt_max_over_tau": self.dt_max,
            "coupling.rel_tolerance": self.rel_tolerance,
            "coupling.abs_tolerance": self.abs_tolerance,
        }


PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("draft",
           doc="a first look: the regime (steady or stick-slip) and the trend of a point, at "
               "the cells of `make demo` (about one cell across ε at the contact line), steps "
               "that let the contact line cross half a cell, loose coupling",
           contact_line_size=0.12, interface_size=0.12, wall_size=0.5, eps_cap=1.0,
           contact_line_step=0.5, dt_max=0.05, rel_tolerance=1e-4, abs_tolerance=1e-8,
           scheme="backward_euler"),
    Preset("standard",
           doc="numbers to quote with their error: the paper preset's contact-line and meniscus "
               "cells (the slow-speed rotations need them to be within 3 %, docs/accuracy.md), "
               "with coarser wall cells, the contact line crossing a fifth of a cell per step "
               "and a looser coupling; BDF2 in time (at these steps backward Euler's stick-slip "
               "period is ≈ 10 % long, docs/accuracy.md)",
           contact_line_size=0.05, interface_size=0.05, wall_size=0.3, eps_cap=0.4,
           contact_line_step=0.2, dt_max=0.05, rel_tolerance=1e-5, abs_tolerance=1e-9,
           scheme="bdf2"),
    Preset("paper",
           doc="the paper scenes' resolution (docs/paper_scene.md): 0.05ℓ = 0.4ε at the contact "
               "line, the contact line moving ≤ 0.1 of a cell per step (0.005ℓ, the rule of "
               "docs/coupled.md), the schema's coupling tolerances, BDF2 in time",
           contact_line_size=0.05, interface_size=0.05, wall_size=0.2, eps_cap=0.4,
           contact_line_step=0.1, dt_max=0.02, rel_tolerance=1e-6, abs_tolerance=1e-10,
           scheme="bdf2"),
)}
CHOICES = (NONE, *PRESETS)


def check_name(name: Any, key: str = "fidelity") -> str:
    """The preset name, or a SceneError naming the key, the value and the allowed choices."""
    if name not in CHOICES:
        raise SceneError(f"{key} = {name!r} is not allowed: choose one of {', '.join(CHOICES)}")
    return name


def apply_preset(data: dict, name: str, eps_over_ell: float,
                 inertia: bool = False) -> dict[str, Any]:
    """Fill `data` (a nested scene dict) with the preset's keys it does not hold; returns the
    keys filled. Everything already in `data` was given explicitly, so it wins."""
    if name == NONE:
        return {}
    filled = {}
    for dotted, value in PRESETS[name].values(eps_over_ell, inertia).items():
        section, key = dotted.split(".")
        table = data.setdefault(section, {})
        if isinstance(table, dict) and key not in table:
            table[key] = value
            filled[dotted] = value
    return filled


def provenance(scene) -> list[tuple[str, Any, Any]]:
    """(key, the scene's value, the preset's value) for each key of the scene's preset: where the
    two differ the scene set the key itself."""
    from soft_wetting.config.scales import derived_groups

    if scene.fidelity == NONE:
        return []
    out = []
    preset = PRESETS[scene.fidelity].values(derived_groups(scene).eps_over_ell,
                                            scene.fluid.inertia)
    for dotted, value in preset.items():
        section, key = dotted.split(".")
        out.append((dotted, getattr(getattr(scene, section), key), value))
    return out


def measured(path: Path = MEASURED_CSV) -> dict[str, list[dict[str, str]]]:
    """The measured rows per preset (preset, scene, measure, error, against, wall_time_s, source,
    command); a preset without rows is not measured."""
    if not path.is_file():
        return {}
    out: dict[str, list[dict[str, str]]] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(line for line in fh if not line.startswith("#")):
            out.setdefault(row["preset"], []).append(row)
    return out


def _shown(value: Any) -> str:
    return f"{value:g}" if isinstance(value, int | float) else str(value)


def describe(scene, path: Path = MEASURED_CSV) -> list[str]:
    """`validate`'s lines: the preset in use, its keys, and each preset's measured error and
    cost (or "not measured")."""
    lines = [f"fidelity: {scene.fidelity}"
             + ("" if scene.fidelity != NONE else " (the scene's own numerical controls)")]
    for key, value, preset in provenance(scene):
        where = ("as the preset" if value == preset
                 else f"the scene's own; the preset's: {_shown(preset)}")
        lines.append(f"  {key} = {_shown(value)} ({where})")
    rows = measured(path)
    lines.append("fidelity presets, measured (relative error, wall time of the time loop):")
    for name in PRESETS:
        groups: dict[tuple, list[dict[str, str]]] = {}
        for r in rows.get(name, []):
            groups.setdefault((r["scene"], r["against"], r["wall_time_s"], r["source"],
                               r["command"]), []).append(r)
        if not groups:
            lines.append(f"  {name:<9} not measured")
        for (where, against, wall, source, command), found in groups.items():
            errors = ", ".join(f"{r['measure']} {100 * float(r['error']):+.2g} %" for r in found)
            lines.append(f"  {name:<9} {errors}; {float(wall):.3g} s")
            lines.append(f"  {'':<9} ({where}, against {against}; {source}: {command})")
    return lines
