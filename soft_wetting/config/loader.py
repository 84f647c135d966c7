"""Load a scene: defaults < scene file < sweep overrides < `--set section.key=value`.

Every rejection is a `SceneError` whose message names the key, the value and the allowed range (or
the closest valid key), so the CLI can print one line and exit with status 2.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

from soft_wetting.config.schema import PETSC_SUBPROBLEMS, SECTIONS, Scene
from soft_wetting.errors import SceneError

TOP_LEVEL_SCALARS = ("name", "description", "fidelity")


def load_scene(path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = (),
               extra: dict | None = None, fidelity: str | None = None) -> Scene:
    """Read a scene file (or the defaults if `path` is None), apply overrides, validate.

    `extra` is a nested dict merged after the file (sweep parameters); `overrides` are
    `section.key=value` strings (the CLI's `--set`), applied last. `fidelity` (the CLI's
    `--fidelity`) replaces the scene's `fidelity` key; the preset then fills only the keys that
    none of these gave (`soft_wetting.config.fidelity`).
    """
    data: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise SceneError(f"scene file '{path}' does not exist")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"scene file '{path}' is not valid TOML: {exc}") from None
        _resolve_mesh_file(data, path.parent)
    if extra:
        _merge(data, extra)
    for item in overrides:
        key, value = parse_override(item)
        _merge(data, _nest(key, value))
        if key == "mesh.file":
            _resolve_mesh_file(data, Path.cwd())
    _apply_fidelity(data, fidelity)
    scene = build_scene(data)
    check_consistency(scene)
    return scene


def _apply_fidelity(data: dict, override: str | None) -> None:
    """Fill the keys `data` does not give from its preset (the override's, else the scene's)."""
    from soft_wetting.config import fidelity as presets
    from soft_wetting.config.scales import derived_groups

    if override is not None:
        data["fidelity"] = presets.check_name(override, "--fidelity")
    name = data.get("fidelity", presets.NONE)
    if name == presets.NONE:
        return
    presets.check_name(name)
    # ε/ℓ of the scene as given (the preset changes no physics, so no other key moves it)
    given = build_scene(data)
    try:
        eps_over_ell = derived_groups(given).eps_over_ell
    except (ZeroDivisionError, OverflowError, ValueError):
        eps_over_ell = 0.0  # no cap; check_consistency names the scales that overflow
    presets.apply_preset(data, name, eps_over_ell, inertia=given.fluid.inertia)


def _resolve_mesh_file(data: dict, base: Path) -> None:
    """A relative `mesh.file` names a file beside the scene (or, from `--set`, the working
    directory): make it absolute, so the run directory's scene.toml finds it from anywhere."""
    mesh = data.get("mesh")
    value = mesh.get("file") if isinstance(mesh, dict) else None
    if isinstance(value, str) and value and not Path(value).is_absolute():
        mesh["file"] = str((base / value).resolve())


def parse_override(item: str) -> tuple[str, Any]:
    """`fluid.viscosity_liquid=2e-3` -> ('fluid.viscosity_liquid', 0.002); values are TOML."""
    if "=" not in item:
        raise SceneError(f"--set '{item}': expected section.key=value")
    key, raw = (s.strip() for s in item.split("=", 1))
    if not key:
        raise SceneError(f"--set '{item}': empty key")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word: a string such as kelvin_voigt
    return key, value


def _nest(dotted: str, value: Any) -> dict:
    parts = dotted.split(".")
    out: dict = {}
    cur = out
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    cur[parts[-1]] = value
    return out


def _merge(base: dict, new: dict) -> None:
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _merge(base[k], v)
        else:
            base[k] = v


def _unknown(key: str, allowed: list[str], where: str) -> SceneError:
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else f"; allowed: {', '.join(allowed)}"
    return SceneError(f"unknown key '{where}{key}'{hint}")


def build_scene(data: dict) -> Scene:
    """Turn a nested dict into a validated Scene (types and ranges; consistency comes after)."""
    allowed_top = [*TOP_LEVEL_SCALARS, *SECTIONS, "petsc"]
    for key in data:
        if key not in allowed_top:
            raise _unknown(key, allowed_top, "")
    kwargs: dict[str, Any] = {}
    top_fields = {f.name: f for f in fields(Scene)}
    for key in TOP_LEVEL_SCALARS:
        if key in data:
            kwargs[key] = _check_value(key, data[key], top_fields[key].metadata)
    for section in SECTIONS:
        raw = data.get(section, {})
        if not isinstance(raw, dict):
            raise SceneError(f"'{section}' must be a table ([{section}]), got {raw!r}")
        cls = top_fields[section].default_factory
        kwargs[section] = _build_section(cls, raw, section)
    kwargs["petsc"] = _check_petsc(data.get("petsc", {}))
    return Scene(**kwargs)


def _build_section(cls, raw: dict, section: str):
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, value in raw.items():
        if key not in known:
            raise _unknown(key, list(known), f"{section}.")
        values[key] = _check_value(f"{section}.{key}", value, known[key].metadata)
    return cls(**values)


def _fmt(x: float) -> str:
    return "nan" if math.isnan(x) else "inf" if x == math.inf else "-inf" if x == -math.inf \
        else f"{x:g}"


def _interval(meta: dict) -> str:
    lo, hi = meta["lo"], meta["hi"]
    left = "(" if meta.get("lo_open") or lo == -math.inf else "["
    inf_allowed = hi == math.inf and meta.get("allow_inf")
    right = ")" if (meta.get("hi_open") or hi == math.inf) and not inf_allowed else "]"
    return f"{left}{_fmt(lo)}, {_fmt(hi)}{right}"


def _check_value(key: str, value: Any, meta: dict) -> Any:
    kind = meta.get("kind")
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    if kind in ("float", "float?"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{key} = {value!r}: expected a number{unit}")
        value = float(value)
        if math.isnan(value):
            raise SceneError(f"{key} = nan is not a number: allowed {_interval(meta)}{unit}")
        if math.isinf(value) and not (value > 0 and meta.get("allow_inf")):
            finite = "" if meta.get("allow_inf") else ", a finite number"
            raise SceneError(f"{key} = {_fmt(value)} is out of range: allowed {_interval(meta)}"
                             f"{unit}{finite}")
        lo, hi = meta["lo"], meta["hi"]
        below = value <= lo if meta.get("lo_open") else value < lo
        above = value >= hi if meta.get("hi_open") else value > hi
        if below or above:
            raise SceneError(f"{key} = {value:g}{unit} is out of range: allowed {_interval(meta)}"
                             f"{unit}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{key} = {value!r}: expected a whole number")
        if not meta["lo"] <= value <= meta["hi"]:
            raise SceneError(f"{key} = {value} is out of range: allowed [{meta['lo']}, "
                             f"{meta['hi']}]")
        return value
    if kind == "choice":
        choices = meta["choices"]
        if value not in choices:
            close = difflib.get_close_matches(str(value), choices, n=1, cutoff=0.5)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise SceneError(f"{key} = {value!r} is not allowed: choose one of "
                             f"{', '.join(choices)}{hint}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise SceneError(f"{key} = {value!r}: expected true or false")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise SceneError(f"{key} = {value!r}: expected a string")
        return value
    raise AssertionError(f"schema field {key} has no kind")  # a schema bug, not user input


def _check_petsc(raw: Any) -> dict:
    if not isinstance(raw, dict):
        raise SceneError(f"'petsc' must be a table of sub-problems, got {raw!r}")
    out = {}
    for sub, opts in raw.items():
        if sub not in PETSC_SUBPROBLEMS:
            raise _unknown(sub, list(PETSC_SUBPROBLEMS), "petsc.")
        if not isinstance(opts, dict):
            raise SceneError(f"petsc.{sub} must be a table of PETSc options, got {opts!r}")
        for k, v in opts.items():
            if isinstance(v, (dict, list)):
                raise SceneError(f"petsc.{sub}.{k} = {v!r}: a PETSc option takes a scalar value")
        out[sub] = dict(opts)
    return out


def check_consistency(scene: Scene) -> None:
    """Cross-field rules: combinations that no physics or numerics can honour."""
    _check_scales(scene)
    f, s, g, fo = scene.fluid, scene.solid, scene.geometry, scene.forcing
    m, t = scene.mesh, scene.time
    ell = (s.surface_tension or f.surface_tension) / s.shear_modulus
    given = [k for k in ("speed_ratio", "speed", "flux") if getattr(fo, k) is not None]
    if len(given) > 1:
        raise SceneError("forcing: give only one of speed_ratio, speed, flux "
                         f"(got {', '.join(given)})")
    prescribed = fo.load in ("phase_field", "gaussian", "uniform")
    if prescribed and f.model != "none":
        raise SceneError(f"forcing.load = '{fo.load}' prescribes the traction on the solid, so no "
                         f"fluid is simulated: set fluid.model = 'none' (got '{f.model}')")
    if fo.load == "fluid" and f.model == "none":
        raise SceneError("forcing.load = 'fluid' but fluid.model = 'none': a speed with no fluid "
                         "to drive it; prescribe a load (phase_field, gaussian, uniform) or add "
                         "a fluid")
    if fo.load == "none" and f.model == "none" and given:
        raise SceneError(f"forcing.{given[0]} is set but there is neither a fluid nor a prescribed "
                         "load to move")
    if prescribed and s.model == "rigid":
        raise SceneError(f"forcing.load = '{fo.load}' on solid.model = 'rigid': a prescribed "
                         "traction needs a deformable solid (elastic or kelvin_voigt)")
    if f.model == "two_phase":
        eps = f.interface_width
        if eps >= ell:
            raise SceneError(f"fluid.interface_width = {eps:g} m must be smaller than "
                             f"ℓ = γ_s/G0 = {ell:g} m (allowed (0, {ell:g}) m)")
        for key in ("interface_size_over_ell", "contact_line_size_over_ell"):
            h = getattr(m, key) * ell
            if h > eps:
                raise SceneError(f"mesh.{key} = {getattr(m, key):g} (= {h:g} m) is coarser than "
                                 f"ε = {eps:g} m: allowed (0, {eps / ell:g}]")
    if t.scheme == "bdf2" and f.inertia and f.model == "two_phase":
        raise SceneError("time.scheme = 'bdf2' is built for the phase field and the solid, not "
                         "for the Navier-Stokes ∂_t u: with fluid.inertia = true use "
                         "time.scheme = 'backward_euler'")
    if f.gravity > 0 and not f.inertia:
        raise SceneError(f"fluid.gravity = {f.gravity:g} m/s^2 needs fluid.inertia = true "
                         "(in Stokes flow gravity only shifts the pressure of a uniform density)")
    if f.model != "two_phase" and f.contact_angle_deg != 90.0:
        raise SceneError(f"fluid.contact_angle_deg = {f.contact_angle_deg:g} needs "
                         f"fluid.model = 'two_phase' (got '{f.model}')")
    if f.model == "two_phase" and g.radius <= 4 * f.interface_width:
        raise SceneError(f"geometry.radius = {g.radius:g} m is not larger than 4ε = "
                         f"{4 * f.interface_width:g} m: the meniscus would not fit")
    if not t.dt_min_over_tau <= t.dt_over_tau <= t.dt_max_over_tau:
        raise SceneError(f"time.dt_over_tau = {t.dt_over_tau:g} must lie in [dt_min_over_tau, "
                         f"dt_max_over_tau] = [{t.dt_min_over_tau:g}, {t.dt_max_over_tau:g}]")
    if m.file and not Path(m.file).is_file():
        raise SceneError(f"mesh.file = '{m.file}' does not exist (allowed: a mesh file meshio "
                         "reads, or empty to mesh the scene)")
    if m.file and f.model == "none":
        raise SceneError(f"mesh.file = '{m.file}' is read by fluid and coupled scenes; a "
                         "solid-only scene meshes its layer itself (allowed: empty)")
    if m.bulk_size_over_ell < m.interface_size_over_ell:
        raise SceneError(f"mesh.bulk_size_over_ell = {m.bulk_size_over_ell:g} is finer than "
                         f"mesh.interface_size_over_ell = {m.interface_size_over_ell:g}: allowed "
                         f"[{m.interface_size_over_ell:g}, inf)")
    _check_frame(scene)
    _check_reservoir(scene, ell)
    _check_stop_rule(scene)
    _check_kinematics(scene)
    _check_mesh_sizes(scene, ell)
    _check_tube_lengths(scene, ell)
    _check_time(scene, ell)
    _check_output(scene)


# The smallest cell a scene may ask for, as a fraction of the narrowest width it must resolve
# (ε, or a gaussian load's width). The phase-field profile tanh(x/(√2 ε)) is resolved once a few
# cells span ε; at ε/100 a single 2-D feature of width ε already costs ~10⁴ cells per ε², and
# finer cells add dofs (∝ h⁻²) and round-off, not accuracy.
MIN_CELL_OVER_WIDTH = 0.01
# The initial meniscus must sit this many ε from the tube ends: tanh(5/√2) = 0.998, so the ends,
# where the inflow and outflow conditions assume a pure phase, start within 0.2 % of ±1.
MENISCUS_CLEARANCE_EPS = 5.0
# More steps than this (end_time / largest step) cannot finish: even at a millisecond a step it
# is over a day of wall time, and it is what an unintended end time (1e12 τ) looks like.
MAX_STEPS = 1e8
# A plain folder name: what output.run_id may be (no separators, no '.' or '..').
RUN_ID = re.compile(r"[A-Za-z0-9_.\-]+")


FLUID_SETUPS = ("meniscus", "drop", "bubble")


def fluid_setup(scene: Scene) -> str:
    """Which two-phase set-up a scene runs, from its physics: inertia with gravity and no imposed
    speed → "bubble" (a box); a planar scene with no imposed speed and θ ≠ 90° → "drop" (a box);
    anything else → "meniscus" (across the tube). The one rule, for validation and the fluid."""
    f, fo = scene.fluid, scene.forcing
    no_speed = all(getattr(fo, k) in (None, 0.0) for k in ("speed_ratio", "speed", "flux"))
    if f.inertia and f.gravity > 0.0 and no_speed:
        return "bubble"
    if no_speed and scene.geometry.kind == "planar" and abs(f.contact_angle_deg - 90.0) > 1e-9:
        return "drop"
    return "meniscus"


def meniscus_in_tube(scene: Scene) -> bool:
    """True when the run puts a phase-field meniscus across a tube (not a drop or a bubble box)."""
    return scene.fluid.model == "two_phase" and fluid_setup(scene) == "meniscus"


def _check_scales(scene: Scene) -> None:
    """Inputs that are each finite but whose ratios over- or underflow (η_s = 1e300 Pa s ...)."""
    from soft_wetting.config.scales import derived_groups

    s = scene.solid
    keys = (f"solid.surface_tension = {s.surface_tension:g}, solid.shear_modulus = "
            f"{s.shear_modulus:g}, solid.viscosity = {s.viscosity:g}")
    try:
        g = derived_groups(scene)
    except (ZeroDivisionError, OverflowError, ValueError):
        g = None
    bad = g is None or not all(math.isfinite(v) for v in g.as_dict().values()) \
        or not (g.ell > 0 and g.tau > 0 and g.v_ell > 0)
    if bad:
        raise SceneError(f"the scales ℓ = γ_s/G0, τ = η_s/G0, v_ℓ = γ_s/η_s are not finite and "
                         f"positive for {keys} (and the other inputs): allowed are values whose "
                         "ratios stay within the floating-point range")


def _check_mesh_sizes(scene: Scene, ell: float) -> None:
    """Every cell size at least MIN_CELL_OVER_WIDTH of the narrowest width the run resolves."""
    f, fo, m = scene.fluid, scene.forcing, scene.mesh
    if fo.load == "gaussian" and f.model == "none":
        width, name = fo.load_width, "forcing.load_width"
    else:
        width, name = f.interface_width, "ε"
    floor = MIN_CELL_OVER_WIDTH * width / ell
    for key in ("contact_line_size_over_ell", "interface_size_over_ell", "wall_size_over_ell",
                "bulk_size_over_ell"):
        h = getattr(m, key)
        if h < floor:
            raise SceneError(f"mesh.{key} = {h:g} (= {h * ell:g} m) is finer than {name}/100 = "
                             f"{floor * ell:g} m: allowed [{floor:g}, inf) (more cells, no "
                             "accuracy)")


def _check_tube_lengths(scene: Scene, ell: float) -> None:
    """The tube holds the meniscus with clearance; the soft wall holds cells across."""
    f, g, m = scene.fluid, scene.geometry, scene.mesh
    eps = f.interface_width
    if meniscus_in_tube(scene):
        clearance = max(MENISCUS_CLEARANCE_EPS * eps, m.interface_band_over_ell * ell)
        what = (f"max({MENISCUS_CLEARANCE_EPS:g}ε, mesh.interface_band_over_ell·ℓ) = "
                f"{clearance:g} m")
        if g.length < 2 * clearance:
            raise SceneError(f"geometry.length = {g.length:g} m cannot hold the meniscus with "
                             f"{what} on both sides: allowed [{2 * clearance:g}, inf) m")
        lo, hi = clearance / g.length, 1.0 - clearance / g.length
        if not lo <= g.meniscus_position <= hi:
            raise SceneError(f"geometry.meniscus_position = {g.meniscus_position:g} puts the "
                             f"meniscus at z = {g.meniscus_position * g.length:g} m, closer than "
                             f"{what} to a tube end (L = {g.length:g} m): allowed "
                             f"[{lo:.4g}, {hi:.4g}]")
    elif f.model == "two_phase" and g.length <= 4 * eps:
        raise SceneError(f"geometry.length = {g.length:g} m is not larger than 4ε = "
                         f"{4 * eps:g} m: the interface would not fit (allowed ({4 * eps:g}, inf) "
                         "m)")
    deformable = scene.solid.model != "rigid"
    if deformable and g.wall_thickness < 2 * m.contact_line_size_over_ell * ell:
        cells = 2 * m.contact_line_size_over_ell * ell
        raise SceneError(f"geometry.wall_thickness = {g.wall_thickness:g} m does not hold two "
                         f"cells of mesh.contact_line_size_over_ell = "
                         f"{m.contact_line_size_over_ell:g} ℓ across: allowed [{cells:g}, inf) m")


def _check_time(scene: Scene, ell: float) -> None:
    """A run that cannot end, or whose meniscus crosses the whole domain in one step."""
    from soft_wetting.config.scales import derived_groups

    t = scene.time
    steps = t.end_time_over_tau / t.dt_max_over_tau
    if steps > MAX_STEPS:
        raise SceneError(f"time.end_time_over_tau = {t.end_time_over_tau:g} needs at least "
                         f"{steps:.3g} steps of dt_max_over_tau = {t.dt_max_over_tau:g}: allowed "
                         f"(0, {MAX_STEPS * t.dt_max_over_tau:g}] ({MAX_STEPS:.0e} steps)")
    dt = t.dt_max_over_tau if t.adaptive else t.dt_over_tau
    key = "time.dt_max_over_tau" if t.adaptive else "time.dt_over_tau"
    speed = derived_groups(scene).speed_ratio
    length = scene.geometry.length / ell
    if speed * dt >= length:
        raise SceneError(f"V̄ = {speed:g} with {key} = {dt:g} moves the contact line "
                         f"{speed * dt:g} ℓ per step, more than geometry.length = {length:g} ℓ: "
                         f"allowed V̄·Δt in [0, {length:g}) ℓ")


def _check_frame(scene: Scene) -> None:
    """The translating frame is built for the coupled meniscus run (a fluid-loaded deformable
    wall); Stokes has no frame-acceleration term, so a following frame needs inertia off."""
    fr, f, s, fo = scene.frame, scene.fluid, scene.solid, scene.forcing
    if fr.kind == "lab":
        return
    coupled = (f.model == "two_phase" and s.model in ("elastic", "kelvin_voigt")
               and fo.load == "fluid" and fluid_setup(scene) == "meniscus")
    if not coupled:
        raise SceneError(f"frame.kind = '{fr.kind}' is built for the coupled meniscus run "
                         "(fluid.model = 'two_phase', a deformable solid.model, forcing.load = "
                         f"'fluid'); got fluid.model = '{f.model}', solid.model = '{s.model}', "
                         f"forcing.load = '{fo.load}' (allowed here: 'lab')")
    if f.inertia and fr.velocity == "contact_line":
        raise SceneError("frame.velocity = 'contact_line' accelerates the frame, and the "
                         "Navier-Stokes step has no −ρ dV_f/dt term: with fluid.inertia = true "
                         "use frame.velocity = 'mean' (allowed: 'mean')")


def _check_reservoir(scene: Scene, ell: float) -> None:
    """The reservoir inlet drives a meniscus across a tube, and it is the softer spring only
    above twice the tube's radius (soft_wetting.fluid.reservoir: the explicit update's bound)."""
    fo = scene.forcing
    if fo.inlet == "flux":  # an unused radius is only warned about (scene_warnings)
        return
    if not meniscus_in_tube(scene) or fo.load != "fluid":
        raise SceneError("forcing.inlet = 'reservoir' drives a meniscus across the tube "
                         "(fluid.model = 'two_phase', forcing.load = 'fluid', an imposed speed); "
                         "allowed here: 'flux'")
    radius = scene.geometry.radius / ell
    given = fo.reservoir_radius_over_ell
    if given is None or not given > 2.0 * radius:
        shown = "not set" if given is None else f"{given:g}"
        raise SceneError(f"forcing.reservoir_radius_over_ell = {shown}: with forcing.inlet = "
                         f"'reservoir' it must exceed twice the tube radius, allowed "
                         f"({2.0 * radius:.4g}, inf)")
    start = fo.reservoir_start_radius_over_ell
    if start != 0.0 and not 2.0 * radius < start < given:
        raise SceneError(f"forcing.reservoir_start_radius_over_ell = {start:g}: a stiff start "
                         f"must exceed twice the tube radius and stay below "
                         f"forcing.reservoir_radius_over_ell = {given:g}, allowed "
                         f"({2.0 * radius:.4g}, {given:g}), or 0 for none")


def _check_stop_rule(scene: Scene) -> None:
    """"settled" classifies the regime of a coupled run (docs/regimes.md); other drivers have
    no regime to classify."""
    f, s, fo = scene.fluid, scene.solid, scene.forcing
    coupled = (f.model != "none" and s.model in ("elastic", "kelvin_voigt")
               and fo.load == "fluid")
    if scene.time.stop_rule == "settled" and not coupled:
        raise SceneError("time.stop_rule = 'settled' classifies the regime of a coupled run "
                         f"(a fluid-loaded deformable wall); got fluid.model = '{f.model}', "
                         f"solid.model = '{s.model}', forcing.load = '{fo.load}' (allowed here: "
                         "'end_time', 'steady')")


def _check_kinematics(scene: Scene) -> None:
    """The finite-strain wall: a deformable solid, whose Newton factorises afresh."""
    s = scene.solid
    if s.kinematics != "finite":
        return
    if s.model == "rigid":
        raise SceneError("solid.kinematics = 'finite' on solid.model = 'rigid': finite strain "
                         "needs a deformable solid (allowed: 'elastic', 'kelvin_voigt')")
    if scene.solver.solid_factorisation != "fresh":
        raise SceneError(f"solver.solid_factorisation = '{scene.solver.solid_factorisation}' "
                         "with solid.kinematics = 'finite': the finite-strain wall's Newton "
                         "solves factorise their own Jacobians (allowed: 'fresh')")


def _check_output(scene: Scene) -> None:
    """The run directory stays inside output.directory."""
    rid = scene.output.run_id
    if rid and (not RUN_ID.fullmatch(rid) or rid in (".", "..")):
        raise SceneError(f"output.run_id = {rid!r} is not a plain folder name: allowed letters, "
                         "digits and -_. (not '.' or '..'), or empty for the scene's hash")
    if any(c in scene.name for c in "/\\\0"):
        raise SceneError(f"name = {scene.name!r} names the run directory (name-hash): allowed "
                         "any text without '/', '\\' or NUL")


def scene_to_dict(scene: Scene) -> dict:
    """The resolved scene as a nested dict (None values dropped: TOML has no null; fidelity
    "none" dropped too, so scenes without a preset keep the run ids they had before presets)."""
    out: dict[str, Any] = {}
    for f in fields(scene):
        value = getattr(scene, f.name)
        if f.name == "fidelity" and value == "none":
            continue
        if is_dataclass(value):
            out[f.name] = {k.name: getattr(value, k.name) for k in fields(value)
                           if getattr(value, k.name) is not None}
        elif value is not None:
            out[f.name] = value
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "inf" if v == math.inf else repr(v)
    if isinstance(v, int):
        return str(v)
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def scene_to_toml(scene: Scene) -> str:
    """Write the resolved scene as TOML that `load_scene` reads back to the same Scene."""
    d = scene_to_dict(scene)
    lines = [f"{k} = {_toml_value(d[k])}" for k in TOP_LEVEL_SCALARS if k in d]
    for section in SECTIONS:
        lines += ["", f"[{section}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in d[section].items()]
    for sub, opts in d.get("petsc", {}).items():
        lines += ["", f"[petsc.{sub}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in opts.items()]
    return "\n".join(lines) + "\n"


def with_overrides(scene: Scene, **sections: dict) -> Scene:
    """A copy of `scene` with some section fields replaced (programmatic use, validated)."""
    data = scene_to_dict(scene)
    for section, values in sections.items():
        data.setdefault(section, {}).update(values)
    new = build_scene(data)
    check_consistency(new)
    return new


# contact-line travel per step (ℓ) above which the coupled rotations carry a time-step error of
# the order of their accuracy (docs/coupled.md, "the time step")
STEP_TRAVEL_WARNING = 0.005


def scene_warnings(scene: Scene) -> list[str]:
    """Legal but probably unintended settings, for `validate` to print and `run` to log."""
    from soft_wetting.config.scales import derived_groups
    from soft_wetting.plan_cost import bulge_warnings, domain_check, domain_warnings, meniscus_bulge

    out = []
    g = derived_groups(scene)
    m = scene.mesh
    fo = scene.forcing
    if fo.inlet == "flux" and fo.reservoir_radius_over_ell is not None:
        out.append(f"forcing.reservoir_radius_over_ell = {fo.reservoir_radius_over_ell:g} is not "
                   "used: forcing.inlet = 'flux' imposes the inflow profile (set forcing.inlet = "
                   "'reservoir' to feed the tube from the reservoir)")
    if fo.inlet == "flux" and fo.reservoir_start_radius_over_ell != 0.0:
        out.append(f"forcing.reservoir_start_radius_over_ell = "
                   f"{fo.reservoir_start_radius_over_ell:g} is not used: forcing.inlet = 'flux' "
                   "has no reservoir to start stiff")
    if fo.inlet == "reservoir" and fo.reservoir_start_radius_over_ell == 0.0:
        from soft_wetting.fluid.reservoir import scene_fill_time

        fill = scene_fill_time(scene)
        end = scene.time.end_time_over_tau
        if fill is not None and 3.0 * fill > end:
            out.append(f"forcing.speed_ratio = {g.speed_ratio:g}: the reservoir fills over "
                       f"≈ {fill:.3g} τ (an estimate that runs low), more than a third of "
                       f"time.end_time_over_tau = {end:g}, so the run may end still filling: set "
                       "forcing.reservoir_start_radius_over_ell (e.g. 2.5× the tube radius in ℓ) "
                       "to start it stiff (soft_wetting/fluid/reservoir.py)")
    # in a translating frame the meniscus stays in its band (up to its stick-slip excursions)
    lab = scene.frame.kind == "lab"
    if scene.fluid.model == "two_phase" and g.speed_ratio > 0 and lab:
        travel = g.speed_ratio * scene.time.end_time_over_tau
        covered = m.refine_travel_over_ell + m.refine_radius_over_ell
        if travel > covered:
            out.append(f"the meniscus is expected to travel V̄·end_time = {travel:.3g} ℓ but the "
                       f"refinement reaches {covered:.3g} ℓ ahead of it "
                       "(mesh.refine_travel_over_ell + mesh.refine_radius_over_ell): set "
                       f"mesh.refine_travel_over_ell ≥ {travel:.3g} or the contact line will "
                       "leave its fine cells")
    if meniscus_in_tube(scene) and g.speed_ratio > 0 and lab:
        z_end = (scene.geometry.meniscus_position * g.length_over_ell
                 + g.speed_ratio * scene.time.end_time_over_tau)
        room = g.length_over_ell - MENISCUS_CLEARANCE_EPS * g.eps_over_ell
        if z_end > room:
            out.append(f"the meniscus is expected to reach z = {z_end:.4g} ℓ (start + "
                       f"V̄·end_time) but the tube ends at geometry.length = "
                       f"{g.length_over_ell:.4g} ℓ: it would leave through the outlet before "
                       "time.end_time_over_tau; lengthen the tube or shorten the run")
    fo = scene.forcing
    if fo.load in ("phase_field", "gaussian", "uniform") \
            and fo.load_start_time_over_tau >= scene.time.end_time_over_tau:
        out.append(f"forcing.load_start_time_over_tau = {fo.load_start_time_over_tau:g} is not "
                   f"before time.end_time_over_tau = {scene.time.end_time_over_tau:g}: the load "
                   "is never switched on")
    # lab frame only: there the contact line crosses cells and wall material at V̄ every step;
    # in a translating frame a steady state is a fixed point of the step (docs/coupled.md,
    # "The translating frame": the rotations at Δt = 0.05τ and 0.0125τ agree to 0.2 % at V̄ = 1)
    if (scene.fluid.model == "two_phase" and scene.solid.model != "rigid"
            and g.speed_ratio > 0 and lab):
        t = scene.time
        dt = t.dt_max_over_tau if t.adaptive else t.dt_over_tau
        per_step = g.speed_ratio * dt
        if per_step > STEP_TRAVEL_WARNING:
            key = "time.dt_max_over_tau" if t.adaptive else "time.dt_over_tau"
            out.append(f"the contact line may move V̄·Δt = {per_step:.3g} ℓ per step: above "
                       f"{STEP_TRAVEL_WARNING:g} ℓ the rotations carry a time-step error "
                       "(docs/coupled.md, measured at V̄ = 0.1: φ_iso +26 % at 0.01 ℓ per step, "
                       f"+6 % at 0.002 ℓ); set {key} ≤ {STEP_TRAVEL_WARNING / g.speed_ratio:.3g} "
                       "for 10 % rotations")
    out += domain_warnings(domain_check(scene))  # the clamped ends far enough from the meniscus
    out += bulge_warnings(meniscus_bulge(scene))  # the curved meniscus inside its fine band
    return out
