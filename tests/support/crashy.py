"""Planning functions that crash on purpose, for the batch fault tests.

They live in an importable module (not in a test file) so that ``spawn`` worker
processes can unpickle them by name.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Sequence
from typing import Any

import pivotgait

KILL_X = 0.25125
"""A goal x [m] on which :func:`plan_or_die` kills its own process (SIGKILL)."""

RAISE_X = 0.35125
"""A goal x [m] on which :func:`plan_or_die` raises an unexpected ZeroDivisionError."""


def plan_or_die(goal: Sequence[float], **kwargs: Any) -> pivotgait.Plan:
    """:func:`pivotgait.plan`, except for the two poisoned goals."""
    if goal[0] == KILL_X:
        os.kill(os.getpid(), signal.SIGKILL)
    if goal[0] == RAISE_X:
        raise ZeroDivisionError("poisoned goal")
    return pivotgait.plan(goal, **kwargs)


def plan_slowly(goal: Sequence[float], **kwargs: Any) -> pivotgait.Plan:
    """:func:`pivotgait.plan` after 10 ms of sleep: a batch that lasts, for the kill tests."""
    import time

    time.sleep(0.01)
    return pivotgait.plan(goal, **kwargs)
