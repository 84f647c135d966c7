"""Logging and error reporting for every command: one logger, one line per failure.

The lowest layer of the command line, imported by `soft_wetting.cli` and
`soft_wetting.sweep.cli` alike (neither imports the other for it). `LOG` is the project's one
logger: every module logs through it, so `setup_logging` and a run directory's log file see every
message.
"""

from __future__ import annotations

import logging
import os
import sys
import traceback

from soft_wetting.errors import SceneError, SoftWettingError

LOG = logging.getLogger("soft_wetting")


def rank_from_env() -> int:
    """The MPI rank from the launcher's environment, without importing mpi4py."""
    for var in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "SLURM_PROCID"):
        if var in os.environ:
            try:
                return int(os.environ[var])
            except ValueError:
                pass
    return 0


def setup_logging(verbose: bool = False, all_ranks: bool = False) -> None:
    """One line per message on stderr; ranks other than 0 show warnings only (unless
    `all_ranks`, which prefixes every line with its rank)."""
    rank = rank_from_env()
    handler = logging.StreamHandler(sys.stderr)
    prefix = f"[{rank}] " if all_ranks else ""
    handler.setFormatter(logging.Formatter(prefix + "%(message)s"))
    if rank != 0 and not all_ranks:
        handler.setLevel(logging.WARNING)
    LOG.handlers[:] = [handler]
    LOG.setLevel(logging.DEBUG if verbose else logging.INFO)
    LOG.propagate = False


INTERRUPTED = 130  # the shell's status for a process ended by SIGINT (128 + 2)


def _world_size_and_rank() -> tuple[int, int]:
    """MPI size and rank without importing mpi4py for the commands that do not need it."""
    mpi = sys.modules.get("mpi4py.MPI")
    if mpi is not None and mpi.Is_initialized() and not mpi.Is_finalized():
        return mpi.COMM_WORLD.size, mpi.COMM_WORLD.rank
    for var in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "SLURM_NTASKS"):
        if var in os.environ:
            try:
                return int(os.environ[var]), rank_from_env()
            except ValueError:
                pass
    return 1, 0


def _one_line(text: str) -> str:
    return " ".join(text.split())


def call_reporting_errors(func, args) -> int:
    """Run a command handler; any error becomes one line on stderr and a non-zero exit status.

    Project errors keep their status (SceneError 2, SolverError 3); an interrupt is 130; anything
    else is an unexpected error, status 1. `--debug` adds the traceback above the line. Under MPI
    with more than one rank each failing rank prints its line, prefixed with its rank.
    """
    debug = getattr(args, "debug", False)
    try:
        return func(args)
    except KeyboardInterrupt as exc:
        error, line, status = exc, "interrupted", INTERRUPTED
    except SceneError as exc:
        error, line, status = exc, f"scene error: {exc}", exc.exit_status
    except SoftWettingError as exc:
        error, line, status = exc, f"error: {exc}", exc.exit_status
    except Exception as exc:
        detail = _one_line(str(exc))
        hint = "" if debug else " (run with --debug for the traceback)"
        error, status = exc, 1
        line = f"unexpected error: {type(exc).__name__}" + (f": {detail}" if detail else "") + hint
    if debug:
        traceback.print_exception(error)
    size, rank = _world_size_and_rank()
    prefix = f"[rank {rank}] " if size > 1 else ""
    print(prefix + _one_line(line), file=sys.stderr)
    return status
