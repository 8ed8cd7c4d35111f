"""Constructor-time checks: a bad hyperparameter fails at once, naming itself and its allowed range."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def check_int(name: str, value: Any, minimum: int, maximum: int | None = None) -> None:
    """
    :param name: parameter name, used in the message
    :param value: the value given
    :param minimum: smallest allowed value
    :param maximum: largest allowed value, ``None`` for unbounded
    :raises ValueError: when ``value`` is not an int in ``[minimum, maximum]``
    """
    upper = "inf" if maximum is None else str(maximum)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum or (maximum is not None and value > maximum):
        raise ValueError(f"{name} must be an integer in [{minimum}, {upper}], got {_describe(value)}")


def check_float(
    name: str,
    value: Any,
    low: float,
    high: float = math.inf,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    allow_none: bool = False,
) -> None:
    """
    :param name: parameter name, used in the message
    :param value: the value given
    :param low: lower bound of the allowed interval
    :param high: upper bound of the allowed interval
    :param low_inclusive: whether ``low`` itself is allowed
    :param high_inclusive: whether ``high`` itself is allowed
    :param allow_none: whether ``None`` (feature off) is allowed
    :raises ValueError: when ``value`` is not a number in the interval
    """
    if value is None and allow_none:
        return
    interval = f"{'[' if low_inclusive else '('}{low}, {high}{']' if high_inclusive else ')'}"
    suffix = " or None" if allow_none else ""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and not math.isnan(value)
    if ok:
        ok = (value >= low if low_inclusive else value > low) and (value <= high if high_inclusive else value < high)
    if not ok:
        raise ValueError(f"{name} must be a number in {interval}{suffix}, got {_describe(value)}")


def check_schedule(name: str, value: Any, allow_none: bool = False) -> None:
    """
    A positive constant, or a schedule (callable of the progress remaining) positive at the start.

    :param name: parameter name, used in the message
    :param value: a number, a callable or ``None``
    :param allow_none: whether ``None`` (feature off) is allowed
    :raises ValueError: when the value or the schedule's initial value is not positive
    """
    if callable(value):
        schedule: Callable[[float], float] = value
        check_float(f"{name} (schedule value at progress_remaining=1)", schedule(1.0), 0.0, low_inclusive=False)
    else:
        check_float(name, value, 0.0, low_inclusive=False, allow_none=allow_none)
