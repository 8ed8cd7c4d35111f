"""
The zoo as a user runs it, with the shipped ``hyperparams/gr2po.yml``, on fresh seeds: does it land where
the entry's comment says?

    python benchmarks/zoo_check.py --envs Hopper-v5,Walker2d-v5,HalfCheetah-v5,Ant-v5 --seeds 3000 \\
        --out benchmarks/results/zoo_check.json

For each (env, seed): ``python -m rl_zoo3.train --algo gr2po --env ENV --seed SEED --eval-freq -1
--num-threads 1 -f TMP`` (nothing else: the entry's own ``n_timesteps``, sampler and normalisation), then the
saved model is evaluated as the benchmark evaluates (``sb3_gr2po.benchmark.training``): a separate gymnasium
env seeded ``SEED + 10000``, the run's ``vecnormalize.pkl`` loaded and frozen, deterministic actions, 10
episodes. The benchmark runner builds its runs itself; this is the check that the zoo's path (its EnvPool
wrapper, its VecNormalize, its yml parsing) gives the same policy quality. The entry's comment line is kept
next to the numbers. Each finished (env, seed) is written at once; a second call skips those done, unless the
entry's comment has changed since: then the old row moves to ``superseded`` and the new entry is checked.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from zoo_plugins.experiment_manager import default_config_path, entry_comments

ROOT = Path(__file__).resolve().parents[1]
YML = default_config_path()  # the gr2po.yml the zoo trains with


def used_seeds(studies: Path = ROOT / "benchmarks" / "tuning" / "studies.csv") -> set[int]:
    """Seeds a result was selected or reported on: 42-46, 1000-2999, and each study's seed S to S + its trials
    (tune.sh resumes a study with S + the trials done)."""
    import csv
    import re

    used = set(range(42, 47)) | set(range(1000, 3000))
    with studies.open(newline="") as file:
        for row in csv.DictReader(file):
            for seed in re.findall(r"--seed (\d+)", " ".join(row.values())):
                used |= set(range(int(seed), int(seed) + int(row["n_trials"]) + 1))
    return used


def train_with_the_zoo(env_id: str, seed: int, folder: Path, timesteps: int | None = None) -> tuple[Path, float]:
    """
    :param timesteps: the zoo's ``-n`` (default: none, the entry's ``n_timesteps``; a smaller one for tests)
    :return: the run's folder and the zoo's wall-clock seconds
    """
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", "gr2po", "--env", env_id, "--seed", str(seed),
               "--eval-freq", "-1", "--num-threads", "1", "-f", str(folder)]  # fmt: skip
    if timesteps is not None:
        command += ["-n", str(timesteps)]
    start = time.monotonic()
    subprocess.run(command, check=True, env={**os.environ, "PYTHONWARNINGS": "ignore"}, stdout=subprocess.DEVNULL)
    return folder / "gr2po" / f"{env_id}_1", time.monotonic() - start


def entry_normalizes(env_id: str, path: Path = YML) -> bool:
    """Whether the shipped entry trains under VecNormalize (the zoo's ``normalize`` key)."""
    import yaml

    from sb3_gr2po.benchmark.configs import zoo_normalize

    return zoo_normalize(yaml.safe_load(path.read_text())[env_id].get("normalize", False)) is not None


def evaluate_run(run_dir: Path, env_id: str, seed: int, episodes: int = 10) -> tuple[float, float, int]:
    """The benchmark's evaluation of a zoo run's final model. :return: mean, std, the model's transitions"""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_gr2po import GR2PO
    from sb3_gr2po.benchmark.training import EVAL_ENVS, EVAL_SEED_OFFSET

    env = make_vec_env(env_id, n_envs=EVAL_ENVS, seed=seed + EVAL_SEED_OFFSET)
    statistics = run_dir / env_id / "vecnormalize.pkl"
    if entry_normalizes(env_id):  # the entry says; a missing statistics file is an error, not "no normalisation"
        env = VecNormalize.load(str(statistics), env)
        env.training, env.norm_reward = False, False
    model = GR2PO.load(run_dir / f"{env_id}.zip", device="cpu")
    mean, std = evaluate_policy(model, env, n_eval_episodes=episodes, deterministic=True)
    return float(mean), float(std), int(model.num_timesteps)  # type: ignore[arg-type]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", default="Hopper-v5,Walker2d-v5,HalfCheetah-v5,Ant-v5")
    parser.add_argument("--seeds", type=int, nargs="+", default=[3000])
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "zoo_check.json")
    parser.add_argument("--timesteps", type=int, help="the zoo's -n instead of the entry's n_timesteps (tests only)")
    args = parser.parse_args(argv)
    used = used_seeds()
    if any(seed in used for seed in args.seeds):
        parser.error(
            "--seeds must be fresh: not the reported seeds 42-46, the benchmark's tuning and validation seeds "
            "1000-2999, nor a study's seed (studies.csv, plus the trials of its resumes)"
        )
    comments = entry_comments(YML)
    # the fallback entries are not env ids: `default` for any other env, `atari` for Atari games
    unknown = [env_id for env_id in args.envs.split(",") if env_id not in comments or env_id in ("default", "atari")]
    if unknown:
        parser.error(f"--envs must be entries of {YML}, got {unknown}")
    from sb3_gr2po.benchmark.results import write_atomic
    from sb3_gr2po.benchmark.training import git_sha, machine, versions

    data: dict[str, Any] = json.loads(args.out.read_text()) if args.out.exists() else {"results": {}}
    data["protocol"] = __doc__.split("\n\n")[2].replace("\n", " ").strip()
    for env_id in args.envs.split(","):
        for seed in args.seeds:
            done = data["results"].setdefault(env_id, {})
            if str(seed) in done:
                if done[str(seed)]["entry_comment"] == comments[env_id]:
                    continue
                # the entry changed since this row: its check is of an entry that no longer ships; kept, not lost
                data.setdefault("superseded", {}).setdefault(env_id, {}).setdefault(str(seed), []).append(done.pop(str(seed)))
            with tempfile.TemporaryDirectory() as tmp:
                run_dir, wall_s = train_with_the_zoo(env_id, seed, Path(tmp), args.timesteps)
                mean, std, timesteps = evaluate_run(run_dir, env_id, seed)
            done[str(seed)] = {"eval_return": mean, "eval_std": std, "timesteps": timesteps, "wall_s": round(wall_s, 1),
                               "git_sha": git_sha(), "versions": versions(), "machine": machine(1),
                               "entry_comment": comments[env_id]}  # fmt: skip
            write_atomic(args.out, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())
            print(f"{env_id} seed {seed}: eval {mean:.1f} +- {std:.1f} after {timesteps:,} transitions ({wall_s:.0f} s)")


if __name__ == "__main__":
    main()
