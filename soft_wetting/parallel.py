"""Collective failure: work that some ranks do and every rank waits for ends alike on all ranks.

Rank 0 makes the run directory, reads metrics.csv, writes latest.json and summary.json; each rank
writes its own checkpoint file. If one rank raises there while the others go on to the next
barrier, the job hangs (or one rank prints a traceback and the rest wait until the queue kills
them). Wrap such work in `collective`: at its end every rank learns whether any rank failed and
all raise the same project error, the one of the lowest failing rank::

    with collective(comm, f"writing {path}"):
        if comm.rank == 0:
            path.write_text(text)

The block must not itself call collective MPI operations (a failure before one of them would
leave the other ranks waiting in it); `collective` takes the place of the barrier after it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from soft_wetting.errors import SoftWettingError, SolverError


def _project_classes() -> dict[str, type[SoftWettingError]]:
    out: dict[str, type[SoftWettingError]] = {}
    todo = [SoftWettingError]
    while todo:
        cls = todo.pop()
        out.setdefault(cls.__name__, cls)
        todo.extend(cls.__subclasses__())
    return out


def _rebuild(name: str, message: str, default: type[SoftWettingError]) -> SoftWettingError:
    """The error `name`(message), or its nearest base that takes just a message."""
    cls = _project_classes().get(name, default)
    for base in cls.__mro__:
        if isinstance(base, type) and issubclass(base, SoftWettingError):
            try:
                return base(message)
            except TypeError:  # e.g. CouplingError also wants its report
                continue
    return default(message)


def describe(exc: BaseException, what: str, rank: int | None = None) -> tuple[str, str]:
    """(class name, one-line message) of `exc`: project errors keep theirs, others get `what`."""
    if isinstance(exc, SoftWettingError):
        return type(exc).__name__, str(exc)
    where = f" on rank {rank}" if rank is not None else ""
    text = " ".join(str(exc).split())
    return "", f"{what} failed{where}: {type(exc).__name__}: {text}"


class collective:  # noqa: N801  (used like a statement: `with collective(comm, ...):`)
    """Context manager: an exception in the block on any rank becomes one error on every rank.

    Project errors (`SoftWettingError` and subclasses) keep their class and message; anything
    else becomes `error` (default `SolverError`) saying what failed, on which rank, and why. The
    raised error has ``collective = True``: every rank raises it, so a caller may let one rank
    report it. KeyboardInterrupt and SystemExit pass through untouched.
    """

    def __init__(self, comm, what: str, error: type[SoftWettingError] = SolverError):
        self.comm, self.what, self.error = comm, what, error

    def __enter__(self) -> collective:
        return self

    def __exit__(self, etype, exc, tb) -> bool:
        if exc is not None and not isinstance(exc, Exception):
            return False
        comm = self.comm
        size = 1 if comm is None else comm.size
        if size == 1:
            if exc is None:
                return False
            name, message = describe(exc, self.what)
            first = 0
        else:
            from mpi4py import MPI

            first = comm.allreduce(comm.rank if exc is not None else size, op=MPI.MIN)
            if first == size:
                return False
            mine = describe(exc, self.what, comm.rank) if comm.rank == first else None
            name, message = comm.bcast(mine, root=first)
        err = _rebuild(name, message, self.error)
        err.collective = True
        raise err from exc


def on_root[T](comm, fn: Callable[[], T], what: str,
                error: type[SoftWettingError] = SolverError) -> T:
    """`fn()` on rank 0, its result broadcast to every rank; a failure raises on all ranks."""
    result: Any = None
    with collective(comm, what, error):
        if comm is None or comm.rank == 0:
            result = fn()
    if comm is None or comm.size == 1:
        return result
    return comm.bcast(result, root=0)


def is_collective(exc: BaseException) -> bool:
    """True if `exc` was raised by `collective` (so every rank raised the same error)."""
    return bool(getattr(exc, "collective", False))
