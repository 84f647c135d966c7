"""`soft-wetting` command line: run, validate, mesh, analyse, analytic, sweep, info.

dolfinx and PETSc are imported lazily, so `--help`, `validate` and `analytic` work without them.
Flags the parser does not know (`-ksp_view`, `-sw_solid_pc_factor_mat_solver_type mumps` ...) are
handed to PETSc's options database; they beat the scene's `[petsc]` tables.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from soft_wetting import __version__
from soft_wetting.reporting import call_reporting_errors, rank_from_env, setup_logging


def _add_scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default=None,
                   help="scene TOML file (default: the paper's parameters)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SEC.KEY=VAL",
                   help="override a scene key, e.g. --set forcing.speed_ratio=0.3 (repeatable)")
    p.add_argument("--fidelity", default=None, metavar="NAME",
                   help="a preset of the numerical controls (none, draft, standard, paper) for "
                        "the keys the scene and --set do not give; replaces the scene's "
                        "fidelity key")


def _load(args):
    from soft_wetting.config import load_scene

    return load_scene(args.scene, args.overrides, fidelity=args.fidelity)


def cmd_validate(args) -> int:
    from soft_wetting.config import derived_groups, scene_warnings
    from soft_wetting.config.fidelity import describe as describe_fidelity
    from soft_wetting.plan import physics_plan
    from soft_wetting.plan_cost import (
        cost_warnings,
        describe_domain,
        domain_check,
        estimate,
        this_machine,
    )
    from soft_wetting.plan_cost import describe as describe_cost

    scene = _load(args)
    g = derived_groups(scene)
    plan = physics_plan(scene)
    out = [
        f"scene '{scene.name}' is valid" + (f" ({args.scene})" if args.scene else " (defaults)"),
        "scales:",
        f"  ℓ = γ_s/G0          = {g.ell:.4g} m",
        f"  τ = η_s/G0          = {g.tau:.4g} s",
        f"  v_ℓ = γ_s/η_s       = {g.v_ell:.4g} m/s",
        "groups:",
        f"  α_s = γ_s/(G0 h_s)  = {g.alpha_s:.4g}",
        f"  ε/ℓ                 = {g.eps_over_ell:.4g}",
        f"  γ/γ_s               = {g.gamma_ratio:.4g}",
        f"  η/η_s               = {g.eta_ratio:.4g}",
        f"  V̄ = v̄/v_ℓ           = {g.speed_ratio:.4g}   (v̄ = {g.speed:.4g} m/s, "
        f"Φ = {g.flux:.4g} m^3/s)",
        f"  Ca = η v̄/γ          = {g.capillary_number:.4g}",
        f"  R/ℓ, h_s/ℓ, L/ℓ     = {g.radius_over_ell:.4g}, {g.thickness_over_ell:.4g}, "
        f"{g.length_over_ell:.4g}",
        f"  l_D/ℓ = √(Mη)/ℓ     = {g.diffusion_length_over_ell:.4g}   (M = {g.mobility:.4g} "
        f"m^2/(Pa s), M* = {g.mobility_scaled:.4g})",
        "physics plan:",
        *("  " + line for line in plan.describe()),
        *describe_fidelity(scene),
    ]
    warnings = scene_warnings(scene)
    cost = estimate(scene)
    domain = domain_check(scene)
    if cost is not None or domain is not None:
        machine = this_machine()
        out.append("cost (a-priori, docs/paper_scene.md):")
        if cost is not None:
            out += ["  " + line for line in describe_cost(cost, machine)]
            warnings += cost_warnings(cost, machine)
        if domain is not None:
            out += ["  " + line for line in describe_domain(domain)]
    out += [f"warning: {w}" for w in warnings]
    print("\n".join(out))
    return 0


def cmd_run(args) -> int:
    from soft_wetting.run import run_scene

    scene = _load(args)
    summary = run_scene(scene, out=args.out, restart=args.restart)
    if summary is not None and rank_from_env() == 0:
        print(f"run directory: {summary.get('run_directory')}")
    return 0


def cmd_study(args) -> int:
    from soft_wetting import study

    study.check_request(args.vary, args.levels)
    if not args.window > 0.0:
        from soft_wetting.errors import SceneError

        raise SceneError(f"study --window = {args.window:g} is out of range: allowed (0, inf) τ")
    scene = _load(args)
    out = Path(args.out) if args.out else study.default_out(scene, args.vary)
    levels = study.run_study(scene, args.vary, args.levels, out)
    if rank_from_env() != 0:
        return 0
    rows = study.study_table(out, levels, args.window)
    table = study.write_csv(rows, out / "study.csv")
    figure = study.draw(rows, out / "study.png",
                        f"{scene.name}: study of {args.vary} ({args.levels} levels)")
    print("\n".join([*study.describe(rows), *study.limits(rows), f"wrote {table}"]
                    + ([f"wrote {figure}"] if figure else [])))
    return 0


def cmd_mesh(args) -> int:
    import soft_wetting._petsc  # noqa: F401

    from mpi4py import MPI

    from soft_wetting.mesh import build_for_scene, write_mesh

    scene = _load(args)
    result = build_for_scene(scene, MPI.COMM_WORLD)
    out = Path(args.out)
    paths = write_mesh(result, out)
    report = result.report()
    converted = []
    if args.formats and MPI.COMM_WORLD.rank == 0:
        from soft_wetting.mesh.from_file import convert

        for name, path in paths.items():
            if name.endswith(".msh"):
                converted += convert(path, args.formats, out)
    if MPI.COMM_WORLD.rank == 0:
        lines = [f"mesh written to {out}"] + [f"  {k}: {v}" for k, v in report.items()]
        lines += [f"  also as {p.name} (meshio)" for p in converted]
        print("\n".join(lines))
    return 0


def cmd_analyse(args) -> int:
    import json

    from soft_wetting.analysis.regime import analyse_run
    from soft_wetting.errors import SceneError

    run = Path(args.run_dir)
    for name in ("metrics.csv", "scene.toml"):
        if not (run / name).is_file():
            raise SceneError(f"analyse: {run / name} does not exist (RUN_DIR must be a run "
                             "directory with metrics.csv and scene.toml)")
    out = analyse_run(run)
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    lines = [f"{run}: {out['regime']} ({out['reason']})"]
    lines += [f"  {k}: {v:.6g}" if isinstance(v, float) else f"  {k}: {v}"
              for k, v in out.items() if k not in ("regime", "reason")]
    summary = run / "summary.json"
    parts = json.loads(summary.read_text()).get("time_breakdown_s") if summary.is_file() else None
    if parts:  # a finished coupled run: where its wall time went
        total = sum(parts.values())
        lines.append(f"where the time went ({total:.4g} s of the time loop, rank 0):")
        lines += [f"  {k:<12} {v:10.4g} s  {100 * v / total:5.1f} %" for k, v in parts.items()]
    print("\n".join(lines))
    return 0


def cmd_info(args) -> int:
    from soft_wetting.io.rundir import library_versions

    versions = library_versions()
    lines = [f"soft_wetting {__version__}"] + [f"  {k}: {v}" for k, v in versions.items()]
    try:
        from soft_wetting._petsc import PETSc

        pkgs = ("mumps", "superlu_dist", "hypre", "scalapack", "ptscotch", "metis", "parmetis",
                "suitesparse", "ml", "hdf5")
        present = [p for p in pkgs if PETSc.Sys.hasExternalPackage(p)]
        absent = [p for p in pkgs if p not in present]
        lines.append(f"  PETSc packages present: {', '.join(present) or 'none'}")
        lines.append(f"  PETSc packages absent : {', '.join(absent) or 'none'}")
        lines.append(f"  PETSc scalar: {PETSc.ScalarType.__name__}, "
                     f"index bytes: {PETSc.IntType().itemsize}")
    except ImportError as exc:
        lines.append(f"  dolfinx/PETSc not importable: {exc}")
    print("\n".join(lines))
    return 0


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The full parser; `argv` tells which heavy sub-command modules are worth importing."""
    parser = argparse.ArgumentParser(
        prog="soft-wetting",
        description="Dynamic soft wetting: a phase-field meniscus on a Kelvin-Voigt solid "
                    "(FEniCSx). Unknown -flags go to PETSc.")
    parser.add_argument("--version", action="version", version=f"soft_wetting {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--log-all-ranks", action="store_true", help="log on every MPI rank")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an error (default: one line and an exit "
                             "status)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("validate", help="check a scene; print scales, groups and physics plan")
    _add_scene_args(p)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("run", help="run a scene (mpirun -n N soft-wetting run SCENE)")
    _add_scene_args(p)
    p.add_argument("--out", default=None, help="parent of the run directory (default: "
                                                "output.directory of the scene)")
    p.add_argument("--restart", action="store_true",
                   help="continue from the run directory's checkpoint")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("study", help="a ladder of one scene, finer in one control per level: "
                                     "study.csv (errors, dofs, wall time) and study.png")
    _add_scene_args(p)
    p.add_argument("--vary", required=True, metavar="WHAT",
                   help="the control refined per level: mesh (cells × 1/√2), dt (steps × 1/2), "
                        "coupling (tolerances × 1/10) or eps (ε × 1/2 with its cells)")
    p.add_argument("--levels", type=int, default=3, help="levels, the scene itself first "
                                                          "(default 3)")
    p.add_argument("--out", default=None, help="the study's folder (default: output.directory/"
                                               "study_<name>_<vary>); a finished level in it "
                                               "is not run again")
    p.add_argument("--window", type=float, default=0.5,
                   help="the measures are means over the last WINDOW τ of each run (default 0.5)")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("mesh", help="build the scene's mesh and write .msh + XDMF")
    _add_scene_args(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--format", dest="formats", action="append", default=[], metavar="EXT",
                   help="also write the gmsh mesh in this meshio format (vtu, vtk, med, ...: a "
                        "file suffix meshio writes; repeatable); a scene reads it back with "
                        "mesh.file")
    p.set_defaults(func=cmd_mesh)

    p = sub.add_parser("analyse", help="regime of a run directory: steady, stick-slip or "
                                       "unsettled, with φ and v_cl statistics (docs/regimes.md)")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (metrics.csv, scene.toml)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_analyse)

    if "analytic" in (argv or ()):
        from soft_wetting.analytic.cli import register as register_analytic

        register_analytic(sub)
    else:  # scipy's start-up (≈1 s) only for the command that needs it
        sub.add_parser("analytic", help="analytical ridge model (MODEL §5): curve, profile",
                       add_help=False)

    from soft_wetting.sweep.cli import register as register_sweep

    register_sweep(sub)
    p = sub.add_parser("info", help="versions of dolfinx, PETSc, MPI, gmsh; PETSc packages")
    p.set_defaults(func=cmd_info)
    return parser


PETSC_FLAG = re.compile(r"^-[A-Za-z_]\w+$")  # -ksp_view, -sw_solid_pc_type; not -h, -v, --set


def split_petsc_flags(argv: list[str]) -> tuple[list[str], list[str]]:
    """Separate PETSc flags (single dash, long name) and their values from our own arguments.

    A token after a PETSc flag is its value unless it looks like a flag or a scene file
    (ends in .toml), so `run -log_view scene.toml` and `run scene.toml -ksp_type cg` both work.
    """
    ours, petsc = [], []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if PETSC_FLAG.match(tok):
            petsc.append(tok)
            nxt = argv[i + 1] if i + 1 < len(argv) else None
            if nxt is not None and not nxt.endswith(".toml") and (
                not nxt.startswith("-") or _is_number(nxt)
            ):
                petsc.append(nxt)
                i += 1
        else:
            ours.append(tok)
        i += 1
    return ours, petsc


def _is_number(tok: str) -> bool:
    try:
        float(tok)
        return True
    except ValueError:
        return False


def main(argv: list[str] | None = None) -> int:
    """The command; building the parser and the PETSc options are guarded like the handler."""
    argv = sys.argv[1:] if argv is None else argv
    ours, petsc_flags = split_petsc_flags(argv)
    # --debug must act before the parser exists (an import in build_parser can fail too)
    early = argparse.Namespace(debug="--debug" in ours)
    return call_reporting_errors(lambda _: _parse_and_run(ours, petsc_flags), early)


def _parse_and_run(ours: list[str], petsc_flags: list[str]) -> int:
    parser = build_parser(ours)
    args = parser.parse_args(ours)
    setup_logging(args.verbose, args.log_all_ranks)
    if petsc_flags:
        try:
            from soft_wetting._petsc import add_petsc_options
        except ImportError:
            parser.error(f"PETSc flags given ({' '.join(petsc_flags)}) but petsc4py is not "
                         "installed")
        add_petsc_options(petsc_flags)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
