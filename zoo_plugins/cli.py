"""``sb3-gr2po-zoo train|enjoy|plot_train|plot_from_file|all_plots``: the ``rl_zoo3`` console script with GR2PO registered first."""

from zoo_plugins import register


def main() -> None:
    register()
    from rl_zoo3.cli import main as zoo_main

    zoo_main()


if __name__ == "__main__":
    main()
