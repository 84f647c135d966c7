"""`soft-wetting sweep expand|run|task|submit|status|collect SWEEP`.

`register(subparsers)` adds the `sweep` command to the main parser; `main(argv)` is
`python -m soft_wetting.sweep ...` (what the Slurm array script calls). Every handler returns the
exit status. No dolfinx or PETSc is imported here: each point runs in its own process.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from soft_wetting.errors import SceneError
from soft_wetting.plan_cost import this_machine
from soft_wetting.reporting import LOG, call_reporting_errors, setup_logging
from soft_wetting.sweep.plan import task_limits
from soft_wetting.sweep.report import (
    collect_rows,
    expansion_rows,
    format_table,
    plan_rows,
    plan_summary,
    status_rows,
    write_csv,
)
from soft_wetting.sweep.runner import (
    Children,
    check_manifest,
    execute_point,
    run_points,
    stop_children_on_signals,
    write_manifest,
)
from soft_wetting.sweep.slurm import array_ranges, submit, write_script
from soft_wetting.sweep.spec import Sweep, load_sweep, parse_indices, sweep_root
from soft_wetting.sweep.state import (
    STATES,
    PointBusy,
    PointLock,
    is_locked,
    point_state,
    read_json,
)


def _load(args, sticky: bool = True) -> Sweep:
    """Load the sweep; without --set, `sticky` commands reuse the --set recorded in sweep.json.

    `expand` and `submit` record their --set; `run`, `task`, `status` and `collect` given none
    then see the same points (the overrides change the run_ids).
    """
    overrides = list(args.overrides)
    if sticky and not overrides:
        root = sweep_root(args.sweep, args.directory)
        manifest = read_json(root / "sweep.json") if root is not None else None
        recorded = (manifest or {}).get("overrides") or []
        if recorded and all(isinstance(item, str) for item in recorded):
            LOG.info("using the --set of %s: %s", root / "sweep.json", " ".join(recorded))
            overrides = recorded
    return load_sweep(args.sweep, overrides, args.directory)


def _indices(args, sweep: Sweep) -> list[int]:
    if getattr(args, "only", None):
        return parse_indices(args.only, len(sweep.points))
    return list(range(len(sweep.points)))


def cmd_expand(args) -> int:
    sweep = _load(args, sticky=False)
    path = write_manifest(sweep)
    print(f"sweep '{sweep.name}': {len(sweep.points)} points ({sweep.mode}) of "
          f"{sweep.scene_path.name}, every one valid")
    print(format_table(expansion_rows(sweep)))
    print(f"written {path}")
    return 0


def cmd_run(args) -> int:
    sweep = _load(args)
    check_manifest(sweep)
    write_manifest(sweep)
    indices = _indices(args, sweep)
    jobs = args.jobs or sweep.run.jobs
    LOG.info("sweep '%s': %d of %d points, %d at a time, %s per point", sweep.name, len(indices),
             len(sweep.points), jobs, f"{sweep.run.ranks} rank(s)")
    started = time.perf_counter()
    outcomes = run_points(sweep, indices, jobs=jobs, force=args.force)
    rows = [{"index": o.index, "run_id": o.run_id, "result": o.result,
             "seconds": round(o.seconds, 2), "restarted": o.restarted, "message": o.message}
            for o in outcomes]
    print(format_table(rows))
    failed = [o.index for o in outcomes if o.result in ("interrupted", "failed", "cancelled")]
    counts = {r: sum(o.result == r for o in outcomes)
              for r in ("done", "stopped", "skipped", "busy", "cancelled", "interrupted",
                        "failed")}
    print(f"sweep '{sweep.name}': " + ", ".join(f"{n} {r}" for r, n in counts.items())
          + f" in {time.perf_counter() - started:.1f} s; logs in {sweep.logs_dir}")
    if failed:
        print(f"failed or not started: {','.join(map(str, failed))} (retry with --only "
              f"{','.join(map(str, failed))})", file=sys.stderr)
        return 1
    return 0


def cmd_task(args) -> int:
    sweep = _load(args)
    index = args.index
    if index is None:
        env = os.environ.get("SLURM_ARRAY_TASK_ID")
        if env is None:
            raise SceneError("sweep task: give --index I (or run inside a Slurm array, which sets "
                             "SLURM_ARRAY_TASK_ID)")
        try:
            index = int(env)
        except ValueError:
            raise SceneError(f"sweep task: SLURM_ARRAY_TASK_ID = {env!r} is not an index") from None
    if not 0 <= index < len(sweep.points):
        raise SceneError(f"sweep task: point {index} does not exist: allowed 0 to "
                         f"{len(sweep.points) - 1}")
    check_manifest(sweep)
    if not sweep.manifest_path.exists():
        write_manifest(sweep)
    point = sweep.points[index]
    children = Children()
    with stop_children_on_signals(children):
        outcome = execute_point(sweep, point, force=args.force, children=children)
    print(f"point {index} ({point.label()}) {outcome.result}"
          + (f" after {outcome.seconds:.1f} s" if outcome.seconds else "")
          + (f": {outcome.message}" if outcome.message else "")
          + f"; run_id {point.run_id}")
    return outcome.exit_code


SUBMIT_LOCK_WAIT_S = 60.0


def cmd_submit(args) -> int:
    """Submit under the folder's submit.lock, so that two submissions into one folder take turns
    (each point is then guarded by its own lock while it runs)."""
    sweep = _load(args, sticky=False)
    lock = PointLock(sweep.root / "submit.lock", wait=SUBMIT_LOCK_WAIT_S)
    try:
        lock.acquire()
    except PointBusy:
        raise SceneError(f"sweep submit: another submission into {sweep.root} has held "
                         f"{lock.path} for over {SUBMIT_LOCK_WAIT_S:g} s: wait for it or give "
                         "another --directory") from None
    try:
        _refuse_other_running_sweep(sweep)
        return _submit(sweep, args)
    finally:
        lock.release()


def _refuse_other_running_sweep(sweep: Sweep) -> None:
    """A folder whose sweep.json lists other points (another sweep file of the same name) while
    some of them run: a new submission would make the queued tasks refuse and mix two studies."""
    manifest = read_json(sweep.manifest_path)
    if manifest is None:
        return
    recorded = [p.get("run_id") for p in manifest.get("points", [])]
    if recorded == [p.run_id for p in sweep.points]:
        return
    running = [i for i in range(len(recorded))
               if is_locked(sweep.tasks_dir / f"{i}.lock")]
    if running:
        raise SceneError(f"sweep submit: {sweep.root} holds the points of another sweep "
                         f"(sweep.json), of which {running[:10]} are running: wait for them, "
                         "scancel them, or give another --directory")


def _submit(sweep: Sweep, args) -> int:
    write_manifest(sweep)
    indices = _indices(args, sweep)
    if args.resume:
        states = {i: point_state(sweep, sweep.points[i]).state for i in indices}
        left = {s: sum(v == s for v in states.values()) for s in ("done", "running")}
        indices = [i for i, s in states.items() if s not in ("done", "running")]
        print(f"--resume: {left['done']} done and {left['running']} running points left out, "
              f"{len(indices)} to submit")
        if not indices:
            return 0
    script = write_script(sweep, indices)
    print(f"written {script} ({len(indices)} array tasks)")
    groups = task_limits(sweep, indices)
    if groups is None:
        calls = [()]
    else:  # one array per time limit, each with the limit of its points (docs/sweeps.md)
        concurrent = f"%{sweep.slurm.max_concurrent}" if sweep.slurm.max_concurrent else ""
        calls = [(f"--array={array_ranges(idx)}{concurrent}", f"--time={limit}")
                 for limit, idx in sorted(groups.items())]
        for options in calls:
            print("sbatch " + " ".join(options) + f" {script.name}")
    if args.dry_run:
        return 0
    for options in calls:
        job = submit(script, options=options)
        with open(sweep.root / "slurm_jobs.txt", "a") as fh:
            fh.write(f"{job} {time.strftime('%Y-%m-%d %H:%M:%S')} {len(indices)} tasks "
                     f"{' '.join(options)}\n".replace(" \n", "\n"))
        print(f"submitted job {job}" + (f" ({' '.join(options)})" if options else ""))
    return 0


def cmd_plan(args) -> int:
    for key, value in (("--nodes", args.nodes), ("--cores-per-node", args.cores_per_node),
                       ("--memory-per-node", args.memory_per_node)):
        if value is not None and not value > 0:
            raise SceneError(f"sweep plan: {key} = {value}: allowed (0, inf)")
    machine = this_machine()
    memory = args.memory_per_node * 1e9 if args.memory_per_node else machine.memory_bytes
    cores = args.cores_per_node or machine.cores
    sweep = _load(args)
    print(format_table(plan_rows(sweep, memory, cores)))
    for line in plan_summary(sweep, args.nodes, cores, memory):
        print(line)
    return 0


def cmd_plot(args) -> int:
    from soft_wetting.sweep.diagram import plot_sweep

    sweep = _load(args)
    out = Path(args.out) if args.out else sweep.root / "phase_diagram.png"
    rows = collect_rows(sweep, keep=args.keep)
    path = plot_sweep(sweep, rows, out, args.vertical)
    print(f"written {path} ({sum(r['state'] == 'done' for r in rows)} of {len(rows)} points "
          "done)")
    return 0


def cmd_status(args) -> int:
    sweep = _load(args)
    rows = status_rows(sweep)
    print(format_table(rows, drop_empty=True))
    counts = {s: sum(r["state"] == s for r in rows) for s in STATES}
    print(f"sweep '{sweep.name}': " + ", ".join(f"{n} {s}" for s, n in counts.items() if n)
          + f" of {len(rows)} points")
    return 0


def cmd_collect(args) -> int:
    sweep = _load(args)
    rows = collect_rows(sweep, keep=args.keep)
    out = Path(args.out) if args.out else sweep.root / "results.csv"
    write_csv(rows, out)
    done = sum(r["state"] == "done" for r in rows)
    kept = sum(r["source"] != "run" for r in rows)
    print(f"written {out}: {len(rows)} rows ({done} done"
          + (f", {kept} of them kept from {args.keep}" if kept else "") + ")")
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep", help="sweep TOML file")
    p.add_argument("--directory", default=None, metavar="DIR",
                   help="parent of the sweep's folder (replaces [run] directory)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SEC.KEY=VAL",
                   help="override a scene key in every point (last, after the parameters); "
                        "expand/submit record it in sweep.json and the other commands reuse it "
                        "when given none")


def _keep(p: argparse.ArgumentParser) -> None:
    p.add_argument("--keep", default=None, metavar="CSV",
                   help="an earlier collect CSV: points with no run directory here take its done "
                        "rows (same run_id); the source column says which")


def add_sweep_commands(sub) -> None:
    """The sweep sub-commands, on an argparse sub-parsers object."""
    p = sub.add_parser("expand", help="list the points (index, parameters, run_id); write "
                                      "sweep.json")
    _common(p)
    p.set_defaults(func=cmd_expand)

    p = sub.add_parser("run", help="run the points here, N at a time")
    _common(p)
    p.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="points at a time (default: [run] jobs, 1)")
    p.add_argument("--only", default=None, metavar="I,J,K-L", help="only these points")
    p.add_argument("--force", action="store_true", help="run done points again, from scratch")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("task", help="run one point (what a Slurm array task does)")
    _common(p)
    p.add_argument("--index", type=int, default=None,
                   help="the point (default: $SLURM_ARRAY_TASK_ID)")
    p.add_argument("--force", action="store_true", help="run it even if done, from scratch")
    p.set_defaults(func=cmd_task)

    p = sub.add_parser("submit", help="write slurm_array.sh and submit it with sbatch")
    _common(p)
    p.add_argument("--only", default=None, metavar="I,J,K-L", help="only these points")
    p.add_argument("--dry-run", action="store_true", help="write the script, do not submit")
    p.add_argument("--resume", action="store_true",
                   help="submit only the points that are not done and not running (interrupted "
                        "ones continue from their checkpoint)")
    p.set_defaults(func=cmd_submit)

    p = sub.add_parser("plan", help="a-priori cost of every point: dofs, steps, hours, ranks; "
                                    "the sum and the wall time on N nodes")
    _common(p)
    p.add_argument("--nodes", type=int, default=1, metavar="N", help="nodes (default 1)")
    p.add_argument("--cores-per-node", type=int, default=None, metavar="C",
                   help="cores per node (default: this machine's)")
    p.add_argument("--memory-per-node", type=float, default=None, metavar="GB",
                   help="memory per node in GB (default: this machine's)")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("plot", help="the phase diagram of the collected regimes (png/pdf)")
    _common(p)
    p.add_argument("--out", default=None, metavar="FILE",
                   help="figure (default: <sweep folder>/phase_diagram.png)")
    p.add_argument("--vertical", default=None, metavar="KEY",
                   help="the swept key on the vertical axis (default: the one other than the "
                        "speed, or a single zip table's first key after it)")
    _keep(p)
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("status", help="state of every point: done, running, stopped, interrupted, "
                                      "failed (with the cause), pending (never started)")
    _common(p)
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("collect", help="one CSV row per point: parameters + summary.json scalars")
    _common(p)
    p.add_argument("--out", default=None, metavar="CSV",
                   help="output file (default: <sweep folder>/results.csv)")
    _keep(p)
    p.set_defaults(func=cmd_collect)


def register(subparsers) -> None:
    """Add `sweep` and its sub-commands to the main `soft-wetting` parser."""
    p = subparsers.add_parser("sweep", help="parameter sweeps: expand, run locally, Slurm arrays, "
                                            "status, collect")
    sub = p.add_subparsers(dest="sweep_command", metavar="SUBCOMMAND", required=True)
    add_sweep_commands(sub)


def main(argv: list[str] | None = None) -> int:
    """`python -m soft_wetting.sweep SUBCOMMAND ...`: the sweep commands without the main CLI."""
    parser = argparse.ArgumentParser(prog="python -m soft_wetting.sweep",
                                     description="soft_wetting parameter sweeps")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="sweep_command", metavar="SUBCOMMAND", required=True)
    add_sweep_commands(sub)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    setup_logging(args.verbose)
    return call_reporting_errors(args.func, args)
