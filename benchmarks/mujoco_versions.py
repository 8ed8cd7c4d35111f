"""Do the MuJoCo versions the benchmark rows record simulate gymnasium's v5 tasks alike?

The rows were made across sessions whose venvs had the `mujoco` Python package at 4.0.1, 4.1.0 or 4.2.0 (each row's
``versions`` column says which); the gymnasium-side entries (the constructors' defaults, RL Zoo's PPO and SAC) run on
it, the EnvPool ones on EnvPool's own MuJoCo build. This steps each task with one fixed sequence of uniform random
actions (numpy seed 0, resets seeded by the step count) under each interpreter given, and compares the observation
trajectories with the first one's: bitwise equal, or the step where they first part and by how much.

    python benchmarks/mujoco_versions.py --python VENV_4_2/bin/python --python VENV_4_0/bin/python \
        -o benchmarks/results/mujoco_versions.json

Each interpreter needs gymnasium 1.4.0, its mujoco version and numpy (``pip install mujoco==X gymnasium==1.4.0 imageio``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

TASKS = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5", "InvertedPendulum-v5", "Humanoid-v5")
STEPS = 1000
THRESHOLDS = (1e-15, 1e-12, 1e-6, 1e-2)


def trajectories(out: str) -> None:
    """In the interpreter under test: the observations and the return of each task's fixed random-action run."""
    import gymnasium as gym
    import mujoco
    import numpy as np

    result: dict = {"mujoco": mujoco.__version__, "gymnasium": gym.__version__, "tasks": {}}
    for env_id in TASKS:
        env = gym.make(env_id)
        rng = np.random.default_rng(0)
        env.reset(seed=0)
        observations, total = [], 0.0
        for step in range(STEPS):
            action = rng.uniform(env.action_space.low, env.action_space.high).astype(env.action_space.dtype)
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(obs.tolist())
            total += float(reward)
            if terminated or truncated:
                env.reset(seed=step + 1)
        result["tasks"][env_id] = {"observations": observations, "return": total}
    Path(out).write_text(json.dumps(result))


def compare(pythons: list[str]) -> dict:
    import numpy as np

    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, python in enumerate(pythons):
            out = str(Path(tmp) / f"{i}.json")
            subprocess.run([python, __file__, "--trajectories", out], check=True)
            runs.append(json.loads(Path(out).read_text()))
    reference = runs[0]
    report: dict = {"protocol": __doc__.split("\n\n")[1].replace("\n", " "), "steps": STEPS, "reference": reference["mujoco"],
                    "gymnasium": reference["gymnasium"], "versions": {}}  # fmt: skip
    for run in runs[1:]:
        tasks = {}
        for env_id in TASKS:
            a = np.asarray(run["tasks"][env_id]["observations"])
            b = np.asarray(reference["tasks"][env_id]["observations"])
            gap = np.abs(a - b).max(axis=1)
            tasks[env_id] = {
                "bitwise_equal": bool(np.array_equal(a, b)),
                "first_step_difference": float(gap[0]),
                "first_step_above": {f"{t:g}": (int(np.argmax(gap > t)) if (gap > t).any() else None) for t in THRESHOLDS},
                "max_difference": float(gap.max()),
                "return": run["tasks"][env_id]["return"],
                "reference_return": reference["tasks"][env_id]["return"],
            }
        report["versions"][run["mujoco"]] = tasks
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--python", action="append", default=[], help="an interpreter to compare; the first is the reference")
    parser.add_argument("-o", "--output", type=Path)
    parser.add_argument("--trajectories", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.trajectories:
        trajectories(args.trajectories)
        return
    if len(args.python) < 2 or args.output is None:
        parser.error("give at least two --python interpreters and -o")
    args.output.write_text(json.dumps(compare(args.python), indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
