"""
What a trained policy's evaluation episodes are made of: their length, how they end and the sum of each of the
env's reward terms (issue 9's diagnosis). An evaluation return says how much, not why: on Ant-v5 a policy that
stands still for 1,000 steps collects about 1,000 of healthy reward, one that walks and falls may collect less,
and the two are told apart by the episode's length and its terms. MuJoCo's v5 tasks report their terms in the
step's ``info`` (``reward_forward``, ``reward_ctrl``, ``reward_contact``, ``reward_survive`` on Ant-v5; each
``reward_*`` key is summed, whatever the task).

For each run folder of the runner's work directory (``<work-dir>/<suite>/<run id>``) this loads the model that
folder holds (the last checkpoint of a run in flight, or the finished run's ``final.zip``; see
:func:`~sb3_gr2po.benchmark.training.saved_model`), with the VecNormalize statistics saved beside it, frozen,
where the run had them, and plays ``--episodes`` deterministic episodes on the benchmark's evaluation env
(gymnasium's env, 5 envs seeded ``seed + 10000 + i``). The runner's evaluations use one such env for the whole
run, so its last evaluation meets later start states than this fresh env's: the returns are drawn from the same
policy and start-state distribution as the row's, not the same episodes. Results are merged into ``--out`` by
run id.

    python -m sb3_gr2po.benchmark.episode_terms \\
        benchmarks/in-flight/mujoco-long/Ant-v5__gr2po__shipped__seed42__10000000 \\
        --out benchmarks/results/episode_terms.json
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_gr2po.benchmark.configs import SUITES_FILE, algorithm_class, config_hash, load_suites, resolve_config
from sb3_gr2po.benchmark.results import write_atomic
from sb3_gr2po.benchmark.training import (
    EVAL_ENVS,
    EVAL_SEED_OFFSET,
    git_sha,
    initial_model,
    machine,
    make_eval_env,
    saved_model,
    saved_statistics,
    versions,
)


def add_reward_terms(sums: dict[str, float], info: dict[str, Any]) -> None:
    """Add a step's ``reward_*`` terms (MuJoCo's v5 tasks report them in ``info``) to ``sums``, by name."""
    for key, value in info.items():
        if key.startswith("reward_"):
            sums[key] = sums.get(key, 0.0) + float(value)


def recorded_hash(run_dir: Path) -> str | None:
    """The ``config_hash`` a run folder was trained under: its finished row's (``result.json``), else its last
    checkpoint's (``state.json``); ``None`` for a folder with neither."""
    result, state = run_dir / "result.json", run_dir / "state.json"
    if result.exists():
        return json.loads(result.read_text())["row"]["config_hash"]
    if state.exists():
        return json.loads(state.read_text()).get("config_hash")
    return None


def play(model: Any, env: VecEnv, episodes: int) -> list[dict[str, Any]]:
    """
    :param model: a trained algorithm (its ``predict`` is used, deterministic)
    :param env: the evaluation env (``make_vec_env``'s, under Monitor), its observations normalised as the model was
        trained, its rewards not
    :param episodes: how many episodes, spread over the envs as :func:`evaluate_policy` spreads them
    :return: per episode its return, length, whether it ended by termination (not the time limit) and the sum of
        each ``reward_*`` term of the steps' ``info``, in the order the episodes ended
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    sums: list[defaultdict[str, float]] = [defaultdict(float) for _ in range(env.num_envs)]
    ended: list[dict[str, Any]] = []

    def record(local: dict[str, Any], _: dict[str, Any]) -> None:
        """evaluate_policy's callback: once per env and step, before it counts an episode that ended."""
        i, info = local["i"], local["info"]
        sums[i]["return"] += float(local["reward"])
        sums[i]["length"] += 1
        add_reward_terms(sums[i], info)
        if local["done"]:
            episode = sums[i]
            ended.append(
                {
                    "return": episode.pop("return"),
                    "length": int(episode.pop("length")),
                    "terminated": not info.get("TimeLimit.truncated", False),
                    "terms": {key: round(value, 3) for key, value in sorted(episode.items())},
                }
            )
            sums[i] = defaultdict(float)

    counted = evaluate_policy(model, env, n_eval_episodes=episodes, deterministic=True, callback=record,
                              return_episode_rewards=True)  # fmt: skip
    returns, lengths = cast(tuple[list[float], list[int]], counted)  # return_episode_rewards: the per-episode lists
    # evaluate_policy's own count is the reference: one record per episode it counted, of its length and, up to the
    # VecEnv's float32 rewards summed here (Monitor sums the env's own floats), its return, which is the one kept
    if [e["length"] for e in ended] != [int(n) for n in lengths] or not np.allclose(
        [e["return"] for e in ended], returns, rtol=1e-5, atol=1e-3
    ):
        raise RuntimeError(
            "the episodes recorded are not those evaluate_policy counted (normalised rewards, or a wrapper outside "
            "Monitor that ends episodes?)"
        )
    for episode, value in zip(ended, returns, strict=True):
        episode["return"] = round(float(value), 6)
    return ended


def measure(run_dir: Path, episodes: int, untrained: bool = False, suites_file: Path = SUITES_FILE) -> dict[str, Any]:
    """
    :param run_dir: a run's folder, ``<work-dir>/<suite>/<run id>`` as the runner names it
    :param episodes: how many deterministic evaluation episodes
    :param untrained: play the run's initial policy instead of the saved model: built from its configuration and seed
        as the runner builds it, so the policy of the curve's first evaluation, on the same episodes
    :param suites_file: the suites the folder's run belongs to
    :return: the model's transition count, its episodes and their means (return, length, each term)
    :raises ValueError: when the folder is not one of a suite's runs, the run has no policy (``random``), or
        ``untrained`` is asked of a run trained under another configuration than the one that ships now
    :raises FileNotFoundError: when the folder holds no model, or a run under VecNormalize no statistics beside it
    """
    suite = load_suites(suites_file).get(run_dir.parent.name)
    run = None if suite is None else suite.run_of(run_dir.name)
    if suite is None or run is None:
        raise ValueError(f"{run_dir} is not a run folder of a suite (<work-dir>/<suite>/<run id>)")
    if run.algo == "random":
        raise ValueError(f"{run_dir.name}: a random run has no policy to play")
    resolved = resolve_config(run.algo, run.config, run.env, suite.source)
    recorded, today = recorded_hash(run_dir), config_hash(resolved)
    current = recorded is None or recorded == today
    path = statistics = None
    env: VecEnv
    if untrained:
        if not current:  # a default changed since: the configuration would build another run's initial policy
            raise ValueError(f"{run_dir.name} was trained under config_hash {recorded}, not today's {today}: its "
                             "initial policy cannot be rebuilt")  # fmt: skip
        model = initial_model(resolved, run.env, run.seed, threads=1)
        train_env = model.get_env()
        assert train_env is not None
        env = make_eval_env(run.env, run.seed, train_env)  # its fresh statistics, as at the first evaluation
        train_env.close()
    else:
        path = saved_model(run_dir)
        model = algorithm_class(run.algo).load(path, device="cpu")
        env = make_vec_env(run.env, n_envs=EVAL_ENVS, seed=run.seed + EVAL_SEED_OFFSET)
        statistics = saved_statistics(path)
        if statistics is None and current and resolved["normalize"] is not None:  # raw observations would be wrong
            env.close()
            raise FileNotFoundError(f"{path}: the run trained under VecNormalize, and its statistics are not beside it")
        if statistics is not None:
            env = VecNormalize.load(str(statistics), env)
            env.training, env.norm_reward = False, False  # frozen, and the env's own rewards (the benchmark's protocol)
    try:
        played = play(model, env, episodes)
    finally:
        env.close()
    terms = sorted({key for episode in played for key in episode["terms"]})
    return {
        "model": "untrained (the run's initial policy)" if path is None else str(path.relative_to(run_dir.parent)),
        "vecnormalize": None if statistics is None else str(statistics.relative_to(run_dir.parent)),
        "config_hash": recorded,
        "timesteps": int(model.num_timesteps),
        "episodes": played,
        "mean": {
            "return": round(float(np.mean([e["return"] for e in played])), 3),
            "length": round(float(np.mean([e["length"] for e in played])), 1),
            **{key: round(float(np.mean([e["terms"].get(key, 0.0) for e in played])), 3) for key in terms},
        },
        "episodes_terminated": sum(e["terminated"] for e in played),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", nargs="+", type=Path, help="run folders of the runner's work directory")
    parser.add_argument("--episodes", type=int, default=10, help="deterministic episodes a run (the benchmark's 10)")
    parser.add_argument("--untrained", action="store_true", help="the runs' initial policies (keys RUN_ID@untrained)")
    parser.add_argument("--out", type=Path, required=True, help="JSON file the results are merged into, by run id")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    th.set_num_threads(1)  # as the runner trains and evaluates (machine(1) below says so)
    merged: dict[str, Any] = json.loads(args.out.read_text()) if args.out.exists() else {}
    merged.setdefault("runs", {})
    for run_dir in args.run_dirs:
        result = measure(run_dir, args.episodes, untrained=args.untrained)
        result.update(git_sha=git_sha(), versions=versions(), machine=machine(1))
        key = run_dir.name + ("@untrained" if args.untrained else "")
        merged["runs"][key] = result
        mean = result["mean"]
        print(f"{key}: {result['timesteps']:,} transitions, return {mean['return']:.1f}, length "
              f"{mean['length']:.0f}, {result['episodes_terminated']} of {args.episodes} terminated", flush=True)  # fmt: skip
        result["command"] = "python -m sb3_gr2po.benchmark.episode_terms " + " ".join(
            [
                str(run_dir),
                *(["--untrained"] if args.untrained else []),
                "--episodes",
                str(args.episodes),
                "--out",
                str(args.out),
            ]
        )
    write_atomic(args.out, (json.dumps(merged, indent=1, sort_keys=True) + "\n").encode())


if __name__ == "__main__":
    main(sys.argv[1:])
