"""Exceptions of pivotgait: one root, one subclass per kind of failure.

Every error raised on purpose by the library derives from :class:`PivotgaitError`.
Errors caused by bad input also derive from :class:`ValueError`, so code that
already catches ``ValueError`` keeps working.
"""

from __future__ import annotations

from dataclasses import dataclass, field


class PivotgaitError(Exception):
    """Root of every error the library raises on purpose."""


class InputError(PivotgaitError, ValueError):
    """A value given by the caller is outside its valid range or malformed.

    The message names the bad value and the valid range.
    """


class ProfileError(InputError):
    """A robot profile (built-in or TOML) has a missing, unknown or invalid field."""


@dataclass(frozen=True)
class Attempt:
    """One step count tried by the planner and how it ended.

    Attributes:
        sow: number of Steps-of-Walking tried.
        outcome: ``"certificate"`` (ruled out without solving), ``"infeasible"``,
            ``"limit"`` (goal reached but a limit broken) or ``"ok"``.
        goal_error: closest goal residual reached at this step count [m, rad];
            ``nan`` when no solve was run.
        detail: a short human-readable reason.
    """

    sow: int
    outcome: str
    goal_error: float
    detail: str = ""


@dataclass
class InfeasibleError(PivotgaitError):
    """No plan meeting every limit exists (or was found) within ``k_max`` SoW.

    Attributes:
        message: what failed, in one line.
        attempts: every step count tried, with its outcome.
        closest_goal_error: smallest goal residual reached over all attempts [m, rad].
    """

    message: str
    attempts: tuple[Attempt, ...] = field(default_factory=tuple)
    closest_goal_error: float = float("nan")

    def __post_init__(self) -> None:
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.message
