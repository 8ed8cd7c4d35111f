"""``python -m zoo_plugins.enjoy --algo gr2po ...``: ``python -m rl_zoo3.enjoy ...`` with GR2PO registered first."""

from zoo_plugins import run_zoo_script

if __name__ == "__main__":
    run_zoo_script("enjoy")
