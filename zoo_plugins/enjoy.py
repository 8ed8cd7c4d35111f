"""
The zoo's wrapper-script route, for sessions without the start-up hook:
``python -m zoo_plugins.enjoy --algo gr2po ...`` is ``python -m rl_zoo3.enjoy`` with GR2PO registered first.
"""

from zoo_plugins import register


def main() -> None:
    register()
    from rl_zoo3.enjoy import enjoy

    enjoy()


if __name__ == "__main__":
    main()
