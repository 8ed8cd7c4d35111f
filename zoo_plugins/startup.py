"""
Run at interpreter start-up by ``sb3_gr2po_zoo.pth``: install a post-import hook for ``rl_zoo3``.

Kept to modules the interpreter has already loaded (``os``, ``sys``; not even ``importlib.abc``):
nothing else is imported until the zoo itself is.
Set ``SB3_GR2PO_NO_ZOO_HOOK=1`` to disable it.
"""

import os
import sys

#: zoo modules whose import triggers a registration step, and the step's name in ``registration``
HOOKED_MODULES = {
    "rl_zoo3.utils": "register_algorithm",
    "rl_zoo3.hyperparams_opt": "register_optuna",
    "rl_zoo3.exp_manager": "register_experiment_manager",
}


class _RegisterAfterExec:
    """Wraps a module's loader: execute the module, then run the registration step on it."""

    def __init__(self, loader, step):  # type: ignore[no-untyped-def]
        self._loader = loader
        self._step = step

    def create_module(self, spec):  # type: ignore[no-untyped-def]
        return self._loader.create_module(spec)

    def __getattr__(self, name):  # type: ignore[no-untyped-def]
        # get_source, get_filename, is_package, resource readers...: the wrapped loader's own
        return getattr(self._loader, name)

    def exec_module(self, module):  # type: ignore[no-untyped-def]
        self._loader.exec_module(module)
        from zoo_plugins import registration

        getattr(registration, self._step)(module)


class ZooImportHook:
    """Finds the zoo modules with the other finders, then wraps their loaders."""

    def find_spec(self, fullname, path=None, target=None):  # type: ignore[no-untyped-def]
        step = HOOKED_MODULES.get(fullname)
        if step is None:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(fullname, path, target)
            if spec is not None:
                if spec.loader is not None:
                    spec.loader = _RegisterAfterExec(spec.loader, step)
                return spec
        return None


def install():  # type: ignore[no-untyped-def]
    """Put the hook first on ``sys.meta_path`` (once)."""
    if os.environ.get("SB3_GR2PO_NO_ZOO_HOOK"):
        return
    if not any(isinstance(finder, ZooImportHook) for finder in sys.meta_path):
        sys.meta_path.insert(0, ZooImportHook())


install()
