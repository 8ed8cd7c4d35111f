"""
The zoo's wrapper-script route, for sessions without the start-up hook:
``python -m zoo_plugins.train --algo gr2po ...`` is ``python -m rl_zoo3.train`` with GR2PO registered first.
"""

from zoo_plugins import register


def main() -> None:
    register()
    from rl_zoo3.train import train

    train()


if __name__ == "__main__":
    main()
