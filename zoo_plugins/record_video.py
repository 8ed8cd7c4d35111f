"""
``python -m zoo_plugins.record_video --algo gr2po ...``: ``python -m rl_zoo3.record_video ...``
with GR2PO registered first.
"""

from zoo_plugins import run_zoo_script

if __name__ == "__main__":
    run_zoo_script("record_video")
