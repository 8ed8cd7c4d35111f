"""
MuJoCo's warnings as Python warnings, instead of lines in ``MUJOCO_LOG.TXT``.

MuJoCo prints each warning to stderr *and* appends it to ``MUJOCO_LOG.TXT`` in the working folder.
gymnasium's ``half_cheetah.xml`` sets the ``settotalmass`` compiler attribute, which MuJoCo 4
deprecates, so every HalfCheetah model compiled (each env, each evaluation env) adds a line: a
test run or a benchmark left a 200 kB log behind. :func:`route_mujoco_warnings` installs MuJoCo's
user warning hook so that they become :class:`MuJoCoWarning`\\ s, which Python shows once per message
and which ``-W``/``filterwarnings`` control. The package's command-line tools install it; a library
import does not (MuJoCo's hook is process-wide state), so call it yourself if you want it.
"""

from __future__ import annotations

import warnings


class MuJoCoWarning(UserWarning):
    """A warning MuJoCo raised (its text unchanged)."""


def _warn(message: str) -> None:
    warnings.warn(message, MuJoCoWarning, stacklevel=2)


def route_mujoco_warnings() -> bool:
    """
    Route MuJoCo's warnings to :class:`MuJoCoWarning` (idempotent; leaves another hook in place).

    :return: whether the hook is installed now (``False`` without the ``mujoco`` package, or when
        another hook was there first)
    """
    try:
        import mujoco
    except ImportError:
        return False
    current = mujoco.get_mju_user_warning()
    if current is None:
        mujoco.set_mju_user_warning(_warn)
        return True
    return current is _warn
