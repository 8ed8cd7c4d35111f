"""
The zoo's wrapper-script route, for sessions without the start-up hook:
``python -m zoo_plugins.enjoy --algo gr2po ...`` is ``python -m rl_zoo3.enjoy ...`` with GR2PO registered first.
"""

import runpy

from zoo_plugins import register


def main() -> None:
    register()
    runpy.run_module("rl_zoo3.enjoy", run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
