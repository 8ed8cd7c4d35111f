"""
What registering GR2PO with RL Zoo means: three steps, one per zoo module. Each is idempotent and
takes the module it changes, so the import hook (``startup``) can run it right after that module
executes, before any parser is built, and :func:`register_all` can run them all at once.

Nothing here changes the zoo's code: two dictionaries gain a ``gr2po`` key, and the name
``ExperimentManager`` is bound to :class:`~zoo_plugins.experiment_manager.GR2POExperimentManager`,
its subclass (``rl_zoo3.train`` looks that name up with ``from rl_zoo3.exp_manager import ...``).
"""

from __future__ import annotations

import importlib
import sys
import types

ALGO = "gr2po"
#: set when the zoo's exp_manager was first imported by zoo_plugins.experiment_manager itself (the
#: subclass did not exist yet): that module then binds it when it has finished executing
deferred = False


def register_algorithm(utils: types.ModuleType) -> None:
    """Add GR2PO to ``rl_zoo3.utils.ALGOS`` in place: every ``from rl_zoo3.utils import ALGOS`` sees it."""
    from sb3_gr2po import GR2PO

    utils.ALGOS.setdefault(ALGO, GR2PO)


def register_optuna(hyperparams_opt: types.ModuleType) -> None:
    """Add GR2PO's Optuna sampler and its trial-to-hyperparameters converter."""
    from zoo_plugins.hyperparams_opt import convert_gr2po_params, sample_gr2po_params

    hyperparams_opt.HYPERPARAMS_SAMPLER.setdefault(ALGO, sample_gr2po_params)
    hyperparams_opt.HYPERPARAMS_CONVERTER.setdefault(ALGO, convert_gr2po_params)


def register_experiment_manager(exp_manager: types.ModuleType) -> None:
    """
    Bind ``rl_zoo3.exp_manager.ExperimentManager`` (and ``rl_zoo3.train``'s copy of the name, when
    that module was imported first) to GR2PO's subclass, which runs the zoo's own code for every
    other algorithm. Fails loudly when the installed zoo lacks a method the subclass overrides.
    """
    global deferred
    importing = sys.modules.get("zoo_plugins.experiment_manager")
    if importing is not None and not hasattr(importing, "GR2POExperimentManager"):
        deferred = True  # the zoo was imported by zoo_plugins.experiment_manager itself: it binds the class at its end
        return
    deferred = False
    from zoo_plugins.experiment_manager import GR2POExperimentManager, check_zoo_interface

    check_zoo_interface()
    exp_manager.ExperimentManager = GR2POExperimentManager  # type: ignore[attr-defined]
    train = sys.modules.get("rl_zoo3.train")
    if train is not None and getattr(train, "ExperimentManager", None) is not GR2POExperimentManager:
        train.ExperimentManager = GR2POExperimentManager  # type: ignore[attr-defined]


def register_all() -> None:
    """Import the zoo modules and run every step on them (the hook's work, done explicitly)."""
    register_algorithm(importlib.import_module("rl_zoo3.utils"))
    register_optuna(importlib.import_module("rl_zoo3.hyperparams_opt"))
    register_experiment_manager(importlib.import_module("rl_zoo3.exp_manager"))
