"""Sweep files: a scene, a base layer of overrides and a table of parameter lists → points.

Precedence for every point: scene defaults < scene file < `[base]` < the point's parameters <
`--set`. Every point is resolved and validated with `load_scene` when the sweep is loaded, so a
bad point stops the whole sweep before anything runs, with the point's index in the message.
"""

from __future__ import annotations

import copy
import difflib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from soft_wetting.config.loader import TOP_LEVEL_SCALARS, load_scene
from soft_wetting.config.schema import PETSC_SUBPROBLEMS, SECTIONS, Scene
from soft_wetting.errors import SceneError
from soft_wetting.io.rundir import run_id_for

TOP_KEYS = ("scene", "name", "description", "mode", "base", "parameters", "slurm", "run")
MODES = ("grid", "zip")
COMMANDS = ("run", "validate")
LAUNCHERS = ("mpiexec", "srun")
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
# summary.json keys that `status` shows by default (columns no point has are left out)
DEFAULT_REPORT = ("status", "steps", "t_over_tau", "t_end_over_tau", "final_t_over_tau",
                  "wall_time_s")


@dataclass(frozen=True)
class SlurmOptions:
    """`[slurm]`: what goes into the `#SBATCH` header of the array script."""

    partition: str | None = None
    time: str | None = None
    cpus_per_task: int | None = None
    ntasks: int | None = None
    mem: str | None = None
    account: str | None = None
    qos: str | None = None
    max_concurrent: int | None = None
    extra: tuple[str, ...] = ()
    setup: tuple[str, ...] = ()


@dataclass(frozen=True)
class RunOptions:
    """`[run]`: how one point is run (ranks, launcher, command) and where the results go."""

    ranks: int = 1
    directory: str = "results/sweeps"
    command: str = "run"
    launcher: str = "mpiexec"
    jobs: int = 1
    report: tuple[str, ...] = DEFAULT_REPORT


@dataclass(frozen=True)
class Point:
    """One resolved point of the sweep: its parameters (dotted key → value) and its scene."""

    index: int
    parameters: dict[str, Any]
    scene: Scene
    run_id: str

    def label(self) -> str:
        return ", ".join(f"{k}={format_value(v)}" for k, v in self.parameters.items())


@dataclass(frozen=True)
class Sweep:
    """A loaded, validated sweep. `root` = <output directory>/<name> (absolute)."""

    path: Path
    name: str
    description: str
    scene_path: Path
    mode: str
    base: dict[str, Any]
    parameters: dict[str, list[Any]]
    overrides: tuple[str, ...]
    slurm: SlurmOptions
    run: RunOptions
    root: Path
    points: tuple[Point, ...] = field(repr=False)

    @property
    def runs_dir(self) -> Path:
        return self.root / "runs"

    @property
    def logs_dir(self) -> Path:
        return self.root / "logs"

    @property
    def tasks_dir(self) -> Path:
        return self.root / "tasks"

    @property
    def manifest_path(self) -> Path:
        return self.root / "sweep.json"

    def run_dir(self, point: Point) -> Path:
        return self.runs_dir / point.run_id

    def set_arguments(self, point: Point) -> list[str]:
        """`--set` arguments that give `soft-wetting run SCENE` this point's scene."""
        items = [*flatten(self.base).items(), *point.parameters.items()]
        args: list[str] = []
        for key, value in items:
            args += ["--set", f"{key}={format_value(value)}"]
        for item in self.overrides:
            args += ["--set", item]
        return args

    def manifest(self) -> dict[str, Any]:
        """What `sweep.json` holds: enough to find every point's run directory without the code."""
        return {
            "name": self.name,
            "description": self.description,
            "sweep_file": str(self.path),
            "scene_file": str(self.scene_path),
            "mode": self.mode,
            "base": self.base,
            "parameters": self.parameters,
            "overrides": list(self.overrides),
            "ranks": self.run.ranks,
            "command": self.run.command,
            "root": str(self.root),
            "points": [{"index": p.index, "parameters": p.parameters, "run_id": p.run_id,
                        "run_directory": str(self.run_dir(p))} for p in self.points],
        }


def format_value(value: Any) -> str:
    """A scalar as a TOML literal, which is also what `--set key=VALUE` parses."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value), ensure_ascii=False)  # a TOML basic string


def flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'a': {'b': 1}} → {'a.b': 1}."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def nest(flat: dict[str, Any]) -> dict[str, Any]:
    """{'a.b': 1} → {'a': {'b': 1}}."""
    out: dict[str, Any] = {}
    for dotted, value in flat.items():
        parts = dotted.split(".")
        cur = out
        for part in parts[:-1]:
            cur = cur.setdefault(part, {})
        cur[parts[-1]] = value
    return out


def merge(base: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of `base` with `new` merged into it (tables merged, values replaced)."""
    out = copy.deepcopy(base)
    for key, value in new.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _did_you_mean(key: str, allowed: list[str] | tuple[str, ...], where: str) -> SceneError:
    close = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else f"; allowed: {', '.join(allowed)}"
    return SceneError(f"sweep: unknown key '{where}{key}'{hint}")


def scene_keys() -> list[str]:
    """Every dotted scene key a sweep parameter may name (petsc.* options are free-form)."""
    keys = list(TOP_LEVEL_SCALARS)
    top = {f.name: f for f in fields(Scene)}
    for section in SECTIONS:
        cls = top[section].default_factory
        keys += [f"{section}.{f.name}" for f in fields(cls)]
    return keys


def _check_parameter_key(key: str) -> None:
    parts = key.split(".")
    if parts[0] == "petsc":
        if len(parts) != 3 or parts[1] not in PETSC_SUBPROBLEMS:
            raise SceneError(f"sweep: parameters key '{key}': PETSc options are "
                             f"'petsc.<{'|'.join(PETSC_SUBPROBLEMS)}>.<option>'")
        return
    if key not in scene_keys():
        raise _did_you_mean(key, scene_keys(), "parameters.")
    if parts[0] == "output":
        raise SceneError(f"sweep: parameters key '{key}': the output section is not part of a "
                         "run's physics (nor of its run_id), so the points would share one run "
                         "directory; put it in [base]")


def _check_scalar(where: str, value: Any) -> None:
    if isinstance(value, (dict, list)):
        raise SceneError(f"sweep: {where} = {value!r}: each value must be a single number, "
                         "string or boolean")


def _opt(table: dict, key: str, kind: type, where: str, *, minimum: int | None = None):
    if key not in table:
        return None
    value = table[key]
    if kind is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise SceneError(f"sweep: {where}.{key} = {value!r}: expected a whole number")
    if kind is str and not isinstance(value, str):
        raise SceneError(f"sweep: {where}.{key} = {value!r}: expected a string")
    if minimum is not None and value < minimum:
        raise SceneError(f"sweep: {where}.{key} = {value}: allowed [{minimum}, inf)")
    return value


def _string_list(table: dict, key: str, where: str) -> tuple[str, ...] | None:
    if key not in table:
        return None
    value = table[key]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise SceneError(f"sweep: {where}.{key} = {value!r}: expected a list of strings")
    return tuple(value)


def _check_keys(table: dict, allowed: tuple[str, ...], where: str) -> None:
    for key in table:
        if key not in allowed:
            raise _did_you_mean(key, allowed, where)


def _slurm_options(raw: Any) -> SlurmOptions:
    if not isinstance(raw, dict):
        raise SceneError(f"sweep: 'slurm' must be a table ([slurm]), got {raw!r}")
    allowed = tuple(f.name for f in fields(SlurmOptions))
    _check_keys(raw, allowed, "slurm.")
    kwargs: dict[str, Any] = {}
    for key in ("partition", "time", "account", "qos"):
        kwargs[key] = _opt(raw, key, str, "slurm")
    for key in ("cpus_per_task", "ntasks", "max_concurrent"):
        kwargs[key] = _opt(raw, key, int, "slurm", minimum=1)
    if "mem" in raw:
        mem = raw["mem"]
        if isinstance(mem, int) and not isinstance(mem, bool) and mem > 0:
            kwargs["mem"] = f"{mem}M"
        elif isinstance(mem, str) and re.fullmatch(r"\d+[KMGT]?", mem):
            kwargs["mem"] = mem
        else:
            raise SceneError(f"sweep: slurm.mem = {mem!r}: expected megabytes (an integer) or a "
                             "string such as '4G' or '4000M'")
    if kwargs["time"] is not None and not re.fullmatch(
            r"(\d+-)?\d+(:\d{2}){0,2}", kwargs["time"]):
        raise SceneError(f"sweep: slurm.time = {kwargs['time']!r}: expected a Slurm time such as "
                         "'30', '02:00:00' or '1-12:00:00'")
    extra = _string_list(raw, "extra", "slurm") or ()
    kwargs["extra"] = tuple(line if line.startswith("#SBATCH") else f"#SBATCH {line}"
                            for line in extra)
    for line in kwargs["extra"]:
        if not line.split(maxsplit=1)[1:] or not line.split()[1].startswith("-"):
            raise SceneError(f"sweep: slurm.extra line {line!r}: expected an sbatch option such "
                             "as '--constraint=avx2'")
    kwargs["setup"] = _string_list(raw, "setup", "slurm") or ()
    return SlurmOptions(**kwargs)


def _run_options(raw: Any) -> RunOptions:
    if not isinstance(raw, dict):
        raise SceneError(f"sweep: 'run' must be a table ([run]), got {raw!r}")
    allowed = tuple(f.name for f in fields(RunOptions))
    _check_keys(raw, allowed, "run.")
    kwargs: dict[str, Any] = {}
    for key in ("ranks", "jobs"):
        value = _opt(raw, key, int, "run", minimum=1)
        if value is not None:
            kwargs[key] = value
    directory = _opt(raw, "directory", str, "run")
    if directory is not None:
        kwargs["directory"] = directory
    for key, choices in (("command", COMMANDS), ("launcher", LAUNCHERS)):
        if key in raw:
            if raw[key] not in choices:
                raise SceneError(f"sweep: run.{key} = {raw[key]!r} is not allowed: choose one of "
                                 f"{', '.join(choices)}")
            kwargs[key] = raw[key]
    report = _string_list(raw, "report", "run")
    if report is not None:
        kwargs["report"] = report
    return RunOptions(**kwargs)


def linked_keys(key: str) -> list[str]:
    """'fluid.surface_tension, solid.surface_tension' → both keys (they take values together)."""
    return [k.strip() for k in key.split(",")]


def _parameters(raw: Any) -> dict[str, list[Any]]:
    if not isinstance(raw, dict) or not raw:
        raise SceneError("sweep: [parameters] is missing or empty: give at least one dotted scene "
                         "key with a list of values, e.g. \"forcing.speed_ratio\" = [0.3, 1.0]")
    out: dict[str, list[Any]] = {}
    seen: set[str] = set()
    for key, values in flatten(raw).items():
        keys = linked_keys(key)
        for k in keys:
            _check_parameter_key(k)
            if k in seen:
                raise SceneError(f"sweep: parameters: '{k}' is swept twice (in '{key}' and an "
                                 "earlier key): give it once")
            seen.add(k)
        if not isinstance(values, list):
            raise SceneError(f"sweep: parameters.{key} = {values!r}: expected a list of values, "
                             f"e.g. [{format_value(values)}] (a single value belongs in [base])")
        if not values:
            raise SceneError(f"sweep: parameters.{key} is an empty list: give at least one value")
        for i, v in enumerate(values):
            if len(keys) > 1 and isinstance(v, list):
                if len(v) != len(keys):
                    raise SceneError(f"sweep: parameters.\"{key}\"[{i}] = {v!r}: linked keys "
                                     f"take one value each ({len(keys)}) or one value for all")
                for j, item in enumerate(v):
                    _check_scalar(f"parameters.\"{key}\"[{i}][{j}]", item)
            else:
                _check_scalar(f"parameters.{key}[{i}]", v)
        out[key] = values
    return out


def _expand_linked(key: str, value: Any) -> dict[str, Any]:
    keys = linked_keys(key)
    if len(keys) == 1:
        return {key: value}
    values = value if isinstance(value, list) else [value] * len(keys)
    return dict(zip(keys, values, strict=True))


def _combinations(parameters: dict[str, list[Any]], mode: str) -> list[dict[str, Any]]:
    """Every point's parameters as dotted key → value (linked keys spelled out)."""
    keys = list(parameters)
    if mode == "zip":
        lengths = {k: len(v) for k, v in parameters.items()}
        if len(set(lengths.values())) > 1:
            raise SceneError("sweep: mode = 'zip' needs lists of equal length, got "
                             + ", ".join(f"{k}: {n}" for k, n in lengths.items()))
        rows = zip(*parameters.values(), strict=True)
    else:
        rows = itertools.product(*parameters.values())  # the last key varies fastest
    points = []
    for row in rows:
        params: dict[str, Any] = {}
        for key, value in zip(keys, row, strict=True):
            params.update(_expand_linked(key, value))
        points.append(params)
    return points


def sweep_root(path: str | Path, out: str | Path | None = None) -> Path | None:
    """The sweep's folder (<directory>/<name>) from the file alone, or None if unreadable."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return None
    name = data.get("name", Path(path).stem)
    run = data.get("run", {})
    directory = out if out is not None else (run.get("directory", RunOptions.directory)
                                             if isinstance(run, dict) else None)
    if not isinstance(name, str) or not isinstance(directory, (str, Path)):
        return None
    return Path(directory).resolve() / name


def load_sweep(path: str | Path, overrides: list[str] | tuple[str, ...] = (),
               out: str | Path | None = None) -> Sweep:
    """Read and validate a sweep file; resolve and validate every point's scene.

    `overrides` are `--set section.key=value` strings applied to every point (last); `out`
    replaces `[run] directory`. Relative output directories are taken from the current folder.
    """
    path = Path(path).resolve()
    if not path.is_file():
        raise SceneError(f"sweep file '{path}' does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"sweep file '{path}' is not valid TOML: {exc}") from None
    _check_keys(data, TOP_KEYS, "")
    if "scene" not in data or not isinstance(data["scene"], str):
        raise SceneError(f"sweep file '{path}': 'scene' (the scene file, relative to the sweep "
                         "file) is missing or not a string")
    scene_path = (path.parent / data["scene"]).resolve()
    if not scene_path.is_file():
        raise SceneError(f"sweep: scene = {data['scene']!r}: '{scene_path}' does not exist "
                         "(the path is relative to the sweep file)")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise SceneError(f"sweep: name = {name!r}: use letters, digits, '_', '-' and '.' (it names "
                         "the output folder and the Slurm job)")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SceneError(f"sweep: description = {description!r}: expected a string")
    mode = data.get("mode", "grid")
    if mode not in MODES:
        raise SceneError(f"sweep: mode = {mode!r} is not allowed: choose one of "
                         f"{', '.join(MODES)}")
    base = data.get("base", {})
    if not isinstance(base, dict):
        raise SceneError(f"sweep: 'base' must be a table ([base]), got {base!r}")
    for key, value in flatten(base).items():
        _check_scalar(f"base.{key}", value)
    parameters = _parameters(data.get("parameters"))
    slurm = _slurm_options(data.get("slurm", {}))
    run = _run_options(data.get("run", {}))
    root = (Path(out) if out is not None else Path(run.directory)).resolve() / name
    overrides = tuple(overrides)

    points: list[Point] = []
    seen: dict[str, int] = {}
    for index, params in enumerate(_combinations(parameters, mode)):
        label = ", ".join(f"{k}={format_value(v)}" for k, v in params.items())
        try:
            scene = load_scene(scene_path, overrides, merge(base, nest(params)))
        except SceneError as exc:
            raise SceneError(f"sweep point {index} ({label}): {exc}") from None
        if scene.output.run_id:
            raise SceneError(f"sweep point {index} ({label}): output.run_id = "
                             f"{scene.output.run_id!r} would put every point in one run "
                             "directory; remove it (points are named by their physics)")
        run_id = run_id_for(scene)
        if run_id in seen:
            raise SceneError(f"sweep points {seen[run_id]} and {index} ({label}) resolve to the "
                             f"same scene (run_id {run_id}): remove the duplicate")
        seen[run_id] = index
        points.append(Point(index, params, scene, run_id))
    return Sweep(path=path, name=name, description=description, scene_path=scene_path,
                 mode=mode, base=base, parameters=parameters, overrides=overrides, slurm=slurm,
                 run=run, root=root, points=tuple(points))


def parse_indices(text: str, count: int) -> list[int]:
    """'0,2,5-7' → [0, 2, 5, 6, 7], each checked against the number of points."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise SceneError(f"sweep: point list {text!r}: expected indices such as '0,2,5-7'")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise SceneError(f"sweep: point range '{part}' is empty")
        for i in range(lo, hi + 1):
            if i >= count:
                raise SceneError(f"sweep: point {i} does not exist: allowed 0 to {count - 1}")
            if i not in out:
                out.append(i)
    if not out:
        raise SceneError(f"sweep: point list {text!r} is empty")
    return out
