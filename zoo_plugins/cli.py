"""``sb3-gr2po-zoo train|enjoy|plot_train|plot_from_file|all_plots``: ``rl_zoo3``'s console script, GR2PO registered."""

from zoo_plugins import register


def main() -> None:
    register()
    from rl_zoo3.cli import main as zoo_main

    zoo_main()


if __name__ == "__main__":
    main()
