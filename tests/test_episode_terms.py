"""benchmark.episode_terms: per-episode length, ending and reward-term sums, against hand counts."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env


class _TermsEnv(gym.Env):
    """Each step pays reward_a = 1 and reward_b = -0.5 (plus a non-term key), reward = their sum; an episode started
    with reset seed s (s = 0, 1, ...) terminates after 3 + s steps, unless the time limit (5 steps) cuts it first."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self) -> None:
        self.length, self.t = 3, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.length = 3 + seed
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        info = {"reward_a": 1.0, "reward_b": -0.5, "x_position": 7.0}
        return np.zeros(1, np.float32), 0.5, self.t >= self.length, False, info


class _Zero:
    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return np.zeros((len(observation), 1), np.float32), None


def test_each_episode_has_its_length_ending_and_term_sums():
    from sb3_gr2po.benchmark.episode_terms import play

    # env 0 (seed 0): episodes of 3 steps, terminated; env 1 (seed 1): 4 steps, terminated; env 2 (seed 2): 5 steps,
    # where the time limit of 5 cuts it (terminated and truncated at once count as terminated, as gymnasium has it);
    # env 3 (seed 3): 6 steps wanted, cut to 5 by the time limit: truncated
    env = make_vec_env(lambda: gym.wrappers.TimeLimit(_TermsEnv(), max_episode_steps=5), n_envs=4, seed=0)  # as gym.make
    episodes = play(_Zero(), env, episodes=4)
    by_length = sorted((e["length"], e["terminated"], e["return"], e["terms"]) for e in episodes)
    assert by_length == [
        (3, True, 1.5, {"reward_a": 3.0, "reward_b": -1.5}),
        (4, True, 2.0, {"reward_a": 4.0, "reward_b": -2.0}),
        (5, False, 2.5, {"reward_a": 5.0, "reward_b": -2.5}),
        (5, True, 2.5, {"reward_a": 5.0, "reward_b": -2.5}),
    ]
    # two episodes an env: the sums start again after each episode (not carried over from the first)
    episodes = play(_Zero(), env, episodes=8)
    assert len(episodes) == 8 and all(e["terms"]["reward_a"] == e["length"] for e in episodes)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        play(_Zero(), env, episodes=0)


def test_a_run_folder_is_played_as_trained_and_as_it_started(tmp_path):
    """measure() on a finished run under VecNormalize: --untrained rebuilds the run's initial policy and its first
    evaluation (the same return as the curve's step-0 point); the trained model is played under its saved statistics,
    and refused without them; a run of another configuration, or without a policy, is refused."""
    import argparse
    import json

    import yaml

    from sb3_gr2po.benchmark.__main__ import _train
    from sb3_gr2po.benchmark.configs import SUITES_FILE
    from sb3_gr2po.benchmark.episode_terms import measure
    from sb3_gr2po.benchmark.training import remove_checkpoints

    spec = {"envs": ["Pendulum-v1"], "budget": 4096, "evaluations": 1, "checkpoints": 1, "eval_episodes": 2,
            "runs": [{"algo": "gr2po", "config": "gymnasium-obs-norm", "seeds": [3]},
                     {"algo": "random", "config": "uniform", "seeds": [3]}]}  # fmt: skip
    data = yaml.safe_load(SUITES_FILE.read_text())  # the package's configurations, with a suite of its own
    data["suites"] = {"tiny": spec}
    suites = tmp_path / "suites.yml"
    suites.write_text(yaml.safe_dump(data, sort_keys=False))
    run_dir = tmp_path / "work" / "tiny" / "Pendulum-v1__gr2po__gymnasium-obs-norm__seed3__4096"
    _train(argparse.Namespace(suites_file=str(suites), suite="tiny", run_id=run_dir.name, run_dir=str(run_dir), threads=1))
    first = json.loads((run_dir / "result.json").read_text())["curve"][0]
    assert first["timesteps"] == 0

    untrained = measure(run_dir, 2, untrained=True, suites_file=suites)
    assert untrained["timesteps"] == 0 and untrained["mean"]["return"] == pytest.approx(first["eval_return"], abs=1e-3)
    assert [e["length"] for e in untrained["episodes"]] == [200, 200] and untrained["episodes_terminated"] == 0

    # in flight (its last checkpoint is the state's), then finished as the runner leaves it (final files only)
    in_flight = measure(run_dir, 2, suites_file=suites)
    assert in_flight["model"] == f"{run_dir.name}/checkpoint-4096/model.zip"
    assert in_flight["vecnormalize"] == f"{run_dir.name}/checkpoint-4096/vecnormalize.pkl"
    remove_checkpoints(run_dir)
    (run_dir / "state.json").unlink()
    trained = measure(run_dir, 2, suites_file=suites)
    assert trained["mean"] == in_flight["mean"]  # the same model and statistics, in the runner's two places
    assert trained["timesteps"] == 4096 and trained["model"] == f"{run_dir.name}/final.zip"
    assert trained["vecnormalize"] == f"{run_dir.name}/final_vecnormalize.pkl"
    assert trained["mean"]["return"] != pytest.approx(untrained["mean"]["return"], abs=1e-3)  # another policy
    (run_dir / "final_vecnormalize.pkl").unlink()
    with pytest.raises(FileNotFoundError, match="trained under VecNormalize, and its statistics are not beside it"):
        measure(run_dir, 2, suites_file=suites)

    result = json.loads((run_dir / "result.json").read_text())
    result["row"]["config_hash"] = "0123456789ab"  # trained before a default changed
    (run_dir / "result.json").write_text(json.dumps(result))
    with pytest.raises(ValueError, match="config_hash 0123456789ab, not today's"):
        measure(run_dir, 2, untrained=True, suites_file=suites)
    with pytest.raises(ValueError, match="a random run has no policy"):
        measure(run_dir.with_name("Pendulum-v1__random__uniform__seed3__4096"), 2, suites_file=suites)
