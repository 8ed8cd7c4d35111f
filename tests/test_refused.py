"""
Bad input never reaches the weights: one table, each row a bad input, the exception it must raise,
a fragment of its message, and afterwards the weights, the optimizer state and the normalisation
statistics bitwise as they were. docs/gr2po.md's "What GR2PO refuses" is checked against the table.
"""

from __future__ import annotations

import copy
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_gr2po import GR2PO
from sb3_gr2po.common.optuna_storage import rdb_storage

DOCS = Path(__file__).resolve().parents[1] / "docs" / "gr2po.md"
SMALL = dict(n_steps=16, batch_size=32, n_epochs=2, seed=0)


class Scaled(gym.Wrapper):
    """Multiplies one step's observation or reward by ``factor`` (or makes it NaN)."""

    def __init__(self, env, at: int, what: str, value: float):
        super().__init__(env)
        self.t, self.at, self.what, self.value = 0, at, what, value
        if what == "observation64":
            self.observation_space = spaces.Box(-np.inf, np.inf, env.observation_space.shape, np.float64)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return (obs.astype(np.float64) if self.what == "observation64" else obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.t += 1
        if self.what == "observation64":
            obs = obs.astype(np.float64)
        if self.t >= self.at:
            if self.what == "reward":
                reward = self.value
            elif self.t == self.at:
                obs = np.full_like(obs, self.value)
        return obs, reward, terminated, truncated, info


def _pendulum(n_bad_env: int = 1, **wrapper) -> DummyVecEnv:
    envs = [lambda: gym.make("Pendulum-v1")] * n_bad_env + [lambda: Scaled(gym.make("Pendulum-v1"), **wrapper)]
    return DummyVecEnv(envs)


def _model(env=None, **kwargs) -> GR2PO:
    model = GR2PO("MlpPolicy", env if env is not None else make_vec_env("Pendulum-v1", n_envs=2), **{**SMALL, **kwargs})
    model.learn(32)  # a first update, so the optimizer has state to protect
    return model


def _saved(tmp_path: Path) -> Path:
    _model().save(tmp_path / "m.zip")
    return tmp_path / "m.zip"


def _state(subject: Any) -> Any:
    """Everything that must not change: weights, optimizer state, VecNormalize statistics, the update count."""
    if isinstance(subject, GR2PO):
        env = subject.get_vec_normalize_env()
        stats = (
            None
            if env is None
            else (env.obs_rms.mean.copy(), env.obs_rms.var.copy(), env.obs_rms.count, env.ret_rms.var.copy())
        )
        state = copy.deepcopy((subject.policy.state_dict(), subject.policy.optimizer.state_dict()))
        return state, stats, subject._n_updates  # an undone update is not counted (train/n_updates)
    if isinstance(subject, Path):  # a saved model a refused load or export must leave as it was, byte for byte
        return subject.read_bytes()
    return None  # an env or nothing: the error itself is the check


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, th.Tensor):
        return isinstance(b, th.Tensor) and a.shape == b.shape and bool(th.equal(a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return a == b


@dataclass
class Row:
    id: str
    setup: Callable[[Path], Any]  # makes the subject whose state must survive
    act: Callable[[Any, Path], Any]  # the bad input
    error: type[BaseException]
    fragment: str  # in the message, and in docs/gr2po.md's list


def _env_pool_rows() -> list[Row]:
    from sb3_gr2po.common.envpool_vec_env import EnvPoolVecEnv

    def closed(_):
        env = EnvPoolVecEnv("Pendulum-v1", 2)
        env.close()
        return env

    return [
        Row("envpool-action-rows", lambda _: EnvPoolVecEnv("Pendulum-v1", 2), lambda env, _: env.step(np.zeros((1, 1))),
            ValueError, "actions must have shape (2, 1)"),
        Row("envpool-no-envs", lambda _: None, lambda _, __: EnvPoolVecEnv("Pendulum-v1", 0), ValueError,
            "num_envs must be an integer in [1"),
        Row("envpool-step-after-close", closed, lambda env, _: env.step(np.zeros((2, 1))), RuntimeError,
            "cannot step a closed EnvPoolVecEnv"),
    ]  # fmt: skip


def _export(model_path: Path, tmp_path: Path, output: Path) -> None:
    from sb3_gr2po.export.__main__ import main

    code = main([str(model_path), "-o", str(output)])
    if code != 0:
        raise SystemExit(code)


def _truncated_zip(tmp_path: Path) -> Path:
    path = _saved(tmp_path)
    path.write_bytes(path.read_bytes()[:200])
    return path


def _zoo_resume_with_bad_override(_, tmp_path: Path) -> None:
    train = [sys.executable, "-m", "rl_zoo3.train", "--algo", "gr2po", "--env", "Pendulum-v1", "-f", str(tmp_path / "logs")]
    train += ["--eval-freq", "-1", "-n", "64", "--hyperparams", "n_envs:2", "n_steps:16", "batch_size:32"]
    subprocess.run([*train, "--save-freq", "16"], check=True, capture_output=True, timeout=300)
    checkpoint = tmp_path / "logs" / "gr2po" / "Pendulum-v1_1" / "rl_model_64_steps.zip"
    resumed = subprocess.run(
        [*train, "advantage_clip:-1.0", "-i", str(checkpoint)], capture_output=True, text=True, timeout=300
    )
    if resumed.returncode != 0:
        raise ValueError(resumed.stderr[-2000:])
    raise AssertionError("the zoo resumed with advantage_clip=-1.0")


def _fast_permanent_storage_error(_, tmp_path: Path) -> None:
    start = time.monotonic()
    try:
        rdb_storage(f"sqlite:///{tmp_path}/no/such/folder/x.db", heartbeat_interval=60, grace_period=120, max_retry=1)
    finally:
        assert time.monotonic() - start < 3.0, "a permanent storage error was retried"


ROWS = [
    # construction and load: one validation that both go through
    Row("inf-learning-rate", lambda _: None, lambda _, __: GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, learning_rate=float("inf")),
        ValueError, "learning_rate must be a number in (0.0, inf)"),
    Row("inf-ent-coef", lambda _: None, lambda _, __: GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, ent_coef=float("inf")),
        ValueError, "ent_coef must be a number in [0.0, inf)"),
    Row("inf-normalize-eps", lambda _: None, lambda _, __: GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, normalize_eps=float("inf")),
        ValueError, "normalize_eps must be a number in (0.0, inf)"),
    Row("load-advantage-clip", _saved, lambda path, _: GR2PO.load(path, env=make_vec_env("Pendulum-v1", n_envs=2), advantage_clip=-1.0),
        ValueError, "advantage_clip must be a number in (0.0, inf) or None"),
    Row("load-gamma", _saved, lambda path, _: GR2PO.load(path, gamma=1.5), ValueError, "gamma must be a number in [0.0, 1.0]"),
    Row("load-batch-size", _saved, lambda path, _: GR2PO.load(path, batch_size=0), ValueError, "batch_size must be an integer in [1"),
    Row("load-n-steps", _saved, lambda path, _: GR2PO.load(path, n_steps=0), ValueError, "n_steps must be an integer in [1"),
    Row("load-n-epochs", _saved, lambda path, _: GR2PO.load(path, n_epochs=0), ValueError, "n_epochs must be an integer in [1"),
    Row("load-ppo-file", lambda tmp: PPO("MlpPolicy", "Pendulum-v1", n_steps=16).save(tmp / "ppo.zip") or tmp / "ppo.zip",
        lambda path, _: GR2PO.load(path), ValueError, "must be loaded with that algorithm, e.g. PPO.load()"),
    Row("zoo-resume-bad-override", lambda _: None, _zoo_resume_with_bad_override, ValueError, "advantage_clip must be a number in"),
    # schedules, checked when used
    Row("nan-learning-rate-schedule", lambda _: _model(),
        lambda model, _: (setattr(model, "lr_schedule", lambda _: float("nan")), model.learn(64, reset_num_timesteps=False)),
        ValueError, "learning_rate (schedule value at progress_remaining="),
    Row("negative-clip-range-schedule", lambda _: _model(),
        lambda model, _: (setattr(model, "clip_range", lambda _: -0.1), model.learn(64, reset_num_timesteps=False)),
        ValueError, "clip_range (schedule value at progress_remaining="),
    # updates that would not be finite
    Row("diverging-update", lambda _: _model(target_kl=None, ent_coef=0.0), lambda model, _: (setattr(model, "lr_schedule", lambda _: 1e30), model.learn(32, reset_num_timesteps=False)),
        ValueError, "non-finite gradient (loss"),
    # the defaults' KL stop ends that update after one finite step, the entropy bonus keeps the weights finite: the
    # log-std too large for its exp, the std infinite, and only the updated policy's own samples show it
    # a Categorical of NaN logits: torch's own check raises inside the update, which is undone all the same
    Row("diverging-update-torch-refuses", lambda _: _model(make_vec_env("CartPole-v1", n_envs=2), n_epochs=5),
        lambda model, _: (setattr(model, "lr_schedule", lambda _: 1e38), model.learn(32, reset_num_timesteps=False)),
        ValueError, "a policy that torch refuses (Expected parameter logits"),
    Row("diverging-update-kept-finite", lambda _: _model(), lambda model, _: (setattr(model, "lr_schedule", lambda _: 1e30), model.learn(32, reset_num_timesteps=False)),
        ValueError, "a policy with non-finite actions or log-probabilities after the update"),
    # env outputs, refused on the step that returns them
    Row("nan-observation", lambda _: _model(_pendulum(at=17, what="observation", value=float("nan"))),
        lambda model, _: model.learn(64, reset_num_timesteps=False), ValueError, "non-finite observation from env index 1"),
    Row("float64-observation-beyond-float32", lambda _: _model(_pendulum(at=17, what="observation64", value=1e39)),
        lambda model, _: model.learn(64, reset_num_timesteps=False), ValueError, "non-finite observation from env index 1"),
    Row("nan-observation-under-vecnormalize", lambda _: _model(VecNormalize(_pendulum(n_bad_env=2, at=17, what="observation", value=float("nan")))),
        lambda model, _: model.learn(64, reset_num_timesteps=False), ValueError,
        "non-finite observation from env index 2"),
    Row("returns-overflow-float32", lambda _: _model(_pendulum(at=17, what="reward", value=3e38), gamma=1.0),
        lambda model, _: model.learn(64, reset_num_timesteps=False), ValueError, "the discounted returns (eq. 3) do not fit"),
    *_env_pool_rows(),
    # export and storage
    Row("export-truncated-zip", _truncated_zip, lambda path, tmp: _export(path, tmp, tmp / "out.onnx"), SystemExit, "2"),
    Row("export-unwritable-output", _saved, lambda path, tmp: _export(path, tmp, tmp / "missing" / "out.onnx"), SystemExit, "2"),
    Row("storage-permanent-error", lambda _: None, _fast_permanent_storage_error, Exception, "unable to open database file"),
]  # fmt: skip


@pytest.mark.parametrize("row", ROWS, ids=[row.id for row in ROWS])
def test_refused_and_nothing_changed(row: Row, tmp_path):
    subject = row.setup(tmp_path)
    before = _state(subject)
    with pytest.raises(row.error) as raised:
        row.act(subject, tmp_path)
    assert row.fragment in str(raised.value), str(raised.value)
    assert _equal(_state(subject), before)  # weights, optimizer state, VecNormalize statistics: bitwise
    assert not list(tmp_path.rglob("*.onnx")), "a failed export left a file behind"


def test_the_vecnormalize_statistics_are_those_of_before_the_bad_step():
    model = _model(VecNormalize(_pendulum(n_bad_env=2, at=17, what="observation", value=float("nan"))))
    env = model.get_vec_normalize_env()
    with pytest.raises(ValueError, match="VecNormalize statistics are those of before that step"):
        model.learn(64, reset_num_timesteps=False)
    assert np.isfinite(env.obs_rms.mean).all() and np.isfinite(env.obs_rms.var).all()


def test_ppo_habits_accepted():
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=np.int64(16), gamma=np.float32(0.98), batch_size=np.int32(32))
    assert type(model.n_steps) is int and type(model.gamma) is float and model.batch_size == 32
    model.learn(32)


def test_envpool_spec_has_an_id():
    from sb3_gr2po.common.envpool_vec_env import EnvPoolVecEnv

    assert EnvPoolVecEnv("Hopper-v5", 1).get_attr("spec")[0].id == "Hopper-v5"


def test_the_docs_list_every_refusal():
    text = DOCS.read_text()
    section = text[text.index("### What GR2PO refuses") :]
    section = section[: section.index("\n## ")] if "\n## " in section else section
    for row in ROWS:
        if row.error is not SystemExit:
            assert row.fragment in section, f"docs/gr2po.md does not list {row.id}: {row.fragment!r}"


@pytest.mark.parametrize("where", ["weight", "normalizer"])
def test_a_non_finite_policy_is_refused_before_the_env_is_stepped(where):
    """A NaN set from outside (here as set_parameters or a callback would) never reaches the env as an action."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    steps = []

    class Counting(DummyVecEnv):
        def step_async(self, actions):
            steps.append(actions.copy())
            super().step_async(actions)

    model = GR2PO("MlpPolicy", Counting([lambda: gym.make("Pendulum-v1")] * 2), normalize_observations=True, **SMALL)
    model.learn(32)
    taken = len(steps)
    with th.no_grad():
        if where == "weight":
            model.policy.action_net.weight[0, 0] = float("nan")
        else:
            next(b for name, b in model.policy.named_buffers() if "running_mean" in name)[0] = float("inf")
    with pytest.raises(ValueError, match=r"the policy's \S+ holds NaN or inf .* the env was not stepped"):
        model.learn(32, reset_num_timesteps=False)
    assert len(steps) == taken and all(np.isfinite(a).all() for a in steps)
