"""
RL Baselines3 Zoo integration of GR2PO.

After ``pip install sb3-gr2po`` (regular or editable) the zoo knows ``--algo gr2po`` with no extra
flag: the ``sb3_gr2po_zoo.pth`` file installed next to the package runs :mod:`zoo_plugins.startup`,
which only registers an import hook (no import of rl_zoo3, torch or SB3 at interpreter start-up).
When ``rl_zoo3.utils`` / ``rl_zoo3.hyperparams_opt`` / ``rl_zoo3.exp_manager`` are first imported,
:mod:`zoo_plugins.registration` adds GR2PO to them. :func:`register` does the same explicitly, for
the wrapper scripts (``python -m zoo_plugins.train ...``) and for sessions where the ``.pth`` hook
is disabled (``python -S``, ``SB3_GR2PO_NO_ZOO_HOOK=1``).
"""


def register() -> None:
    """Register GR2PO with RL Zoo now (idempotent); see :mod:`zoo_plugins.registration`."""
    from zoo_plugins.registration import register_all

    register_all()


def run_zoo_script(name: str) -> None:
    """
    Run ``python -m rl_zoo3.<name>`` in this process, GR2PO registered first: the zoo's
    wrapper-script route (``python -m zoo_plugins.train|enjoy|record_video``).

    :param name: ``train``, ``enjoy`` or ``record_video``
    """
    import runpy

    register()
    runpy.run_module(f"rl_zoo3.{name}", run_name="__main__", alter_sys=True)


__all__ = ["register", "run_zoo_script"]
