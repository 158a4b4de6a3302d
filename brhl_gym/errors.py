"""Exceptions raised by brhl-gym.

Every error the package raises on purpose derives from :class:`BRHLError`, and each leaf also subclasses
the builtin that callers would catch anyway (``ValueError``, ``FileNotFoundError``, ...). Messages say
which argument was wrong, what it was and what is allowed.
"""

from __future__ import annotations

import math
import numbers


class BRHLError(Exception):
    """Base class of every error raised on purpose by brhl-gym."""


class ArgumentError(BRHLError, ValueError):
    """An argument has a value outside what is allowed."""


class GaitFileError(BRHLError, ValueError):
    """A gait CSV is malformed: missing columns, NaN, non-increasing percent, too few points."""


class GaitFileNotFoundError(BRHLError, FileNotFoundError):
    """A gait file named by path does not exist."""


class ActionError(BRHLError, ValueError):
    """An action passed to ``step`` is not finite or has the wrong shape."""


class TrialOverError(BRHLError, RuntimeError):
    """``step`` was called after the trial's last step; call ``reset()`` first."""


class LinkageError(BRHLError, ValueError):
    """A four-bar geometry cannot be assembled at the requested knee angle."""


def expect(condition: bool, name: str, value: object, allowed: str) -> None:
    """Raise :class:`ArgumentError` naming the argument unless ``condition`` holds.

    Args:
        condition: what must be true of the argument.
        name: the argument's name as the caller spelled it.
        value: the value that was given.
        allowed: what is allowed, in words (``"a positive number of seconds"``).
    """
    if not condition:
        raise ArgumentError(f"{name} must be {allowed}; got {value!r}")


def is_real(value: object) -> bool:
    """Whether ``value`` is a finite real number (numpy scalars included, ``bool`` not)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
