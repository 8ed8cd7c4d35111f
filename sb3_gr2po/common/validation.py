"""Checks of hyperparameters: a bad value fails at once, naming itself and its allowed range."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import Any


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def check_int(name: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    """
    :param name: parameter name, used in the message
    :param value: the value given (a Python or numpy integer; not a bool)
    :param minimum: smallest allowed value
    :param maximum: largest allowed value, ``None`` for unbounded
    :return: the value as a Python ``int``
    :raises ValueError: when ``value`` is not an integer in ``[minimum, maximum]``
    """
    upper = "inf" if maximum is None else str(maximum)
    is_int = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not is_int or value < minimum or (maximum is not None and value > maximum):
        raise ValueError(f"{name} must be an integer in [{minimum}, {upper}], got {_describe(value)}")
    return int(value)


def check_float(
    name: str,
    value: Any,
    low: float,
    high: float = math.inf,
    low_inclusive: bool = True,
    high_inclusive: bool = False,
    allow_none: bool = False,
) -> float | None:
    """
    :param name: parameter name, used in the message
    :param value: the value given (a Python or numpy number; not a bool, not NaN)
    :param low: lower bound of the allowed interval
    :param high: upper bound of the allowed interval (``inf``: any finite number; pass
        ``high_inclusive=True`` to allow ``inf`` itself)
    :param low_inclusive: whether ``low`` itself is allowed
    :param high_inclusive: whether ``high`` itself is allowed
    :param allow_none: whether ``None`` (feature off) is allowed
    :return: the value as a Python ``float`` (or ``None``)
    :raises ValueError: when ``value`` is not a number in the interval
    """
    if value is None and allow_none:
        return None
    interval = f"{'[' if low_inclusive else '('}{low}, {high}{']' if high_inclusive else ')'}"
    suffix = " or None" if allow_none else ""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and not math.isnan(value)
    if ok:
        ok = (value >= low if low_inclusive else value > low) and (value <= high if high_inclusive else value < high)
    if not ok:
        raise ValueError(f"{name} must be a number in {interval}{suffix}, got {_describe(value)}")
    return float(value)


def check_schedule(name: str, value: Any, allow_none: bool = False, progress_remaining: float = 1.0) -> None:
    """
    A positive, finite constant, or a schedule (callable of the progress remaining) whose value at
    ``progress_remaining`` is one. The algorithm checks schedules again each time it uses them; part
    way (``progress_remaining < 1``) a schedule may also reach 0, as linear schedules do at the end.

    :param name: parameter name, used in the message
    :param value: a number, a callable or ``None``
    :param allow_none: whether ``None`` (feature off) is allowed
    :param progress_remaining: where to evaluate a schedule (1 at the start of training, 0 at the end)
    :raises ValueError: when the value or the schedule's value is not a finite number in the range
    """
    if callable(value):
        schedule: Callable[[float], float] = value
        label = f"{name} (schedule value at progress_remaining={progress_remaining:.4g})"
        check_float(label, schedule(progress_remaining), 0.0, low_inclusive=progress_remaining < 1.0)
    else:
        check_float(name, value, 0.0, low_inclusive=False, allow_none=allow_none)
