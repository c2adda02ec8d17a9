"""Typed errors. Each carries a message a user can act on (the bad field and what is allowed)."""


class TrajGenError(Exception):
    """Base of every error this package raises on purpose."""


class InvalidRequest(TrajGenError, ValueError):
    """A request field is missing, unknown or out of range."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class SolveFailed(TrajGenError):
    """No seed reached the final epsilon with a solution that passes verification."""

    def __init__(self, message: str, attempts: list | None = None,
                 timings: dict[str, float] | None = None,
                 problem_size: dict[str, int] | None = None) -> None:
        super().__init__(message)
        self.attempts = attempts or []
        self.timings = timings or {}  # plan()'s phases, s (as traj.request["timings"])
        self.problem_size = problem_size or {}  # as Trajectory.problem_size


class Cancelled(TrajGenError):
    """The caller asked the solve to stop."""
