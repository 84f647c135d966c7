"""Project errors: each maps to an exit status and a one-line message, never a traceback."""


class SoftWettingError(Exception):
    """Base class; `exit_status` is what the CLI returns."""

    exit_status = 1


class SceneError(SoftWettingError):
    """Bad scene input: names the key, the value and the allowed range."""

    exit_status = 2


class SolverError(SoftWettingError):
    """A solve failed (diverged, NaN, mesh inverted); the run leaves a checkpoint when it can."""

    exit_status = 3


class NotYetImplemented(SoftWettingError):
    """A command or scene combination that a later issue will implement."""

    exit_status = 4
