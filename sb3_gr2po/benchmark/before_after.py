"""
GR2PO's training throughput at two commits, measured side by side: each round trains one model of
each commit in a fresh process (its own git worktree on PYTHONPATH), alternating, so that machine
noise hits both alike; the ratio of the per-commit medians is the result.

    python -m sb3_gr2po.benchmark.before_after BEFORE_REF AFTER_REF --rounds 5 --out benchmarks/results/before_after.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MEASURE = """
import json, time, warnings
import torch as th
th.set_num_threads(1)
warnings.filterwarnings("ignore")
from stable_baselines3.common.env_util import make_vec_env
import sb3_gr2po
from sb3_gr2po import GR2PO
env = make_vec_env({env!r}, n_envs={n_envs}, seed=0)
# target_kl=None: every epoch runs on both sides, whatever either revision's default (0.1 since the defaults after 0.1.0)
model = GR2PO("MlpPolicy", env, n_steps={n_steps}, batch_size={batch_size}, n_epochs={n_epochs}, target_kl=None, seed=0)
model.learn({n_steps} * {n_envs})  # warm-up rollout and update
start = time.perf_counter()
model.learn({timesteps}, reset_num_timesteps=False)
print(json.dumps({{"fps": {timesteps} / (time.perf_counter() - start), "package": sb3_gr2po.__file__}}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--n-steps", type=int, default=256)
    parser.add_argument("--batch-size", type=int, default=1024)
    parser.add_argument("--n-epochs", type=int, default=5)
    parser.add_argument("--rollouts", type=int, default=4, help="timed rollouts (+ updates) per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--out")
    args = parser.parse_args()
    settings = dict(env=args.env, n_envs=args.n_envs, n_steps=args.n_steps, batch_size=args.batch_size, n_epochs=args.n_epochs)
    code = MEASURE.format(**settings, timesteps=args.rollouts * args.n_steps * args.n_envs)
    with tempfile.TemporaryDirectory() as folder:
        trees = {}
        for name in ("before", "after"):
            ref = getattr(args, name)
            trees[name] = Path(folder) / name
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(trees[name]), ref], check=True)
        try:
            shas = {name: subprocess.run(["git", "-C", str(tree), "rev-parse", "--short=10", "HEAD"], capture_output=True,
                                         text=True, check=True).stdout.strip() for name, tree in trees.items()}  # fmt: skip
            rounds: dict[str, list[float]] = {"before": [], "after": []}
            for _ in range(args.rounds):
                for name, tree in trees.items():
                    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
                    command = [sys.executable, "-c", code]
                    output = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True, check=True)
                    result = json.loads(output.stdout.strip().splitlines()[-1])
                    assert result["package"].startswith(str(tree)), result  # the worktree's code, not the installed one
                    rounds[name].append(result["fps"])
        finally:
            for tree in trees.values():
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
    medians = {name: statistics.median(values) for name, values in rounds.items()}
    ratio = medians["after"] / medians["before"]
    for name in ("before", "after"):
        print(f"{name} ({shas[name]}): median {medians[name]:,.0f} transitions/s, rounds {[round(v) for v in rounds[name]]}")
    print(f"after / before = {ratio:.3f}")
    if args.out:
        result = {"settings": settings, "commits": shas, "rounds": rounds, "medians": medians, "after_over_before": ratio,
                  "note": args.note}  # fmt: skip
        Path(args.out).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
