"""The EnvPool adapter against SB3's VecEnv contract, and EnvPool's tasks against gymnasium's."""

import gymnasium as gym
import numpy as np
import pytest

envpool = pytest.importorskip("envpool", reason="envpool not installed: pip install 'sb3-gr2po[envpool]' (.ci/run does)")

from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

from sb3_gr2po import GR2PO  # noqa: E402
from sb3_gr2po.benchmark.envpool_fidelity import random_policy_returns  # noqa: E402  (the measurement behind docs/envpool.md)
from sb3_gr2po.common.envpool_vec_env import EnvPoolVecEnv, make_envpool_vec_env  # noqa: E402


def test_spaces_match_gymnasium():
    for env_id in ("Hopper-v5", "HalfCheetah-v5", "Ant-v5", "Pendulum-v1"):
        env = EnvPoolVecEnv(env_id, 2)
        reference = gym.make(env_id)
        assert env.observation_space.shape == reference.observation_space.shape
        assert env.observation_space.dtype == np.float32
        assert env.action_space == reference.action_space
        assert env.reset().dtype == np.float32


def test_terminal_observation_and_immediate_reset():
    env = EnvPoolVecEnv("Hopper-v5", 3, seed=0)
    env.reset()
    action = np.full((3, 3), 0.9, np.float32)  # falls over within a few dozen steps
    for _ in range(200):
        obs, rewards, dones, infos = env.step(action)
        if dones.any():
            break
    assert dones.any()
    i = int(np.flatnonzero(dones)[0])
    terminal = infos[i]["terminal_observation"]
    assert terminal.shape == (11,) and not np.allclose(terminal, obs[i])
    assert infos[i]["TimeLimit.truncated"] is False  # a fall is a termination
    assert np.abs(obs[i][1:5]).max() < 0.1  # the returned obs starts the new episode (near the initial pose)
    # the next step is a real transition, not EnvPool's silent reset (reward 0, action ignored)
    _, rewards, _, _ = env.step(np.zeros((3, 3), np.float32))
    assert rewards[i] != 0.0
    assert all("terminal_observation" not in info for j, info in enumerate(infos) if not dones[j])


def test_truncation_flags():
    env = EnvPoolVecEnv("Pendulum-v1", 2, seed=0, max_episode_steps=10)
    env.reset()
    for step in range(10):
        _, _, dones, infos = env.step(np.zeros((2, 1), np.float32))
        assert dones.all() == (step == 9)
    assert all(info["TimeLimit.truncated"] for info in infos)
    assert all(info["terminal_observation"].shape == (3,) for info in infos)


def rollout(env, steps=30):
    env.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, env.num_envs, *env.action_space.shape)).astype(np.float32)
    return np.stack([env.step(a)[0] for a in actions])


def test_seeding_reproducible():
    first, second = rollout(EnvPoolVecEnv("Hopper-v5", 2, seed=3)), rollout(EnvPoolVecEnv("Hopper-v5", 2, seed=3))
    np.testing.assert_array_equal(first, second)
    env = EnvPoolVecEnv("Hopper-v5", 2, seed=3)
    assert env.seed(11) == [11, 12]
    reseeded = rollout(env)
    assert not np.array_equal(first, reseeded)
    np.testing.assert_array_equal(reseeded, rollout(EnvPoolVecEnv("Hopper-v5", 2, seed=11)))


def test_get_attr_and_env_method():
    env = EnvPoolVecEnv("Hopper-v5", 2)
    assert env.get_attr("render_mode") == [None, None]
    assert env.env_is_wrapped(gym.Wrapper) == [False, False]
    with pytest.raises(AttributeError):
        env.env_method("render")


def test_gr2po_trains_under_vec_normalize_with_episode_stats():
    env = VecNormalize(make_envpool_vec_env("Hopper-v5", 8, seed=0))
    model = GR2PO("MlpPolicy", env, n_steps=64, batch_size=256, n_epochs=2, seed=0)
    model.learn(8 * 64 * 3)
    assert len(model.ep_info_buffer) > 0 and env.obs_rms.count > 8 * 64 * 3
    assert model.num_timesteps == 8 * 64 * 3


@pytest.mark.parametrize("env_id", ["Hopper-v5", "Walker2d-v5", "InvertedPendulum-v5", "Reacher-v5"])
def test_random_policy_reward_scale_matches_gymnasium(env_id):
    """Mean random-policy episode return: EnvPool vs gymnasium within 4 standard errors and within 25 %."""
    a = random_policy_returns(make_envpool_vec_env(env_id, 8, seed=0), 200, 0)
    b = random_policy_returns(make_vec_env(env_id, 8, seed=0), 200, 0)
    standard_error = np.sqrt(a.var() / len(a) + b.var() / len(b))
    assert abs(a.mean() - b.mean()) <= 4 * standard_error, (a.mean(), b.mean(), standard_error)
    assert abs(a.mean() - b.mean()) <= 0.25 * abs(b.mean()), (a.mean(), b.mean())


@pytest.mark.slow
def test_policy_trained_on_envpool_scores_alike_on_gymnasium():
    env = make_envpool_vec_env("InvertedPendulum-v5", 8, seed=0)
    # settings of the tuned gr2po.yml entry's neighbourhood (benchmarks/tuning)
    model = GR2PO("MlpPolicy", env, n_steps=128, batch_size=256, learning_rate=2e-3, seed=0)
    model.learn(30_720)
    on_envpool, spread = evaluate_policy(model, make_envpool_vec_env("InvertedPendulum-v5", 1, seed=100), 20)
    on_gymnasium, _ = evaluate_policy(model, make_vec_env("InvertedPendulum-v5", 1, seed=100), 20)
    assert on_envpool > 100, "the policy must have learned for the comparison to mean anything"
    assert abs(on_gymnasium - on_envpool) <= max(spread, 0.1 * on_envpool), (on_envpool, spread, on_gymnasium)


def test_zoo_route_vec_env_wrapper(tmp_path):
    import subprocess
    import sys

    config = tmp_path / "envpool.yml"
    config.write_text(
        "Hopper-v5:\n  n_envs: 8\n  n_timesteps: 1024\n  policy: 'MlpPolicy'\n  n_steps: 64\n  batch_size: 256\n"
        "  normalize: true\n  vec_env_wrapper: sb3_gr2po.common.envpool_vec_env.replace_with_envpool\n"
    )
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.train",
            "--algo",
            "gr2po",
            "--env",
            "Hopper-v5",
            "-f",
            "logs",
            "--conf-file",
            str(config),
            "--eval-freq",
            "-1",
            "-n",
            "1024",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    run = tmp_path / "logs" / "gr2po" / "Hopper-v5_1"
    model = GR2PO.load(run / "Hopper-v5.zip")
    assert model.num_timesteps == 1024
    # the pool's episodes reach the zoo's monitor folder (what plot_train reads), not 8 empty files
    from stable_baselines3.common.monitor import load_results

    assert sorted(path.name for path in run.glob("*monitor.csv")) == ["envpool.monitor.csv"]
    episodes = load_results(str(run))  # a random hopper falls within 1,024 steps: episodes of every env
    assert len(episodes) >= 8 and (episodes["l"] > 0).all() and episodes["r"].notna().all()
    # record_video re-applies the saved vec_env_wrapper on envs that render: they stay gymnasium's
    import os

    video = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.record_video", "--algo", "gr2po", "--env", "Hopper-v5", "-f", "logs", "-n", "20",
         "-o", "videos"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )  # fmt: skip
    assert video.returncode == 0, video.stdout[-2000:] + video.stderr[-2000:]
    assert (
        "kept on gymnasium (EnvPool does not render)" in video.stdout and len(list((tmp_path / "videos").glob("*.mp4"))) == 1
    )


def zoo_vec_env(env_id, **kwargs):
    """The zoo's training envs: ``make_vec_env`` of the spec's maker (no render_mode; an env id gets SB3's rgb_array)."""
    spec = gym.spec(env_id)
    return make_vec_env(lambda **env_kwargs: spec.make(**env_kwargs), **kwargs)


def test_replace_with_envpool_keeps_size_and_seed():
    from sb3_gr2po.common.envpool_vec_env import replace_with_envpool

    env = replace_with_envpool(zoo_vec_env("Hopper-v5", n_envs=3, seed=7))
    assert env.num_envs == 3 and env.unwrapped._seed == 7
    np.testing.assert_array_equal(env.reset(), EnvPoolVecEnv("Hopper-v5", 3, seed=7, observation_dtype=np.float64).reset())


def test_replace_with_envpool_removes_only_empty_monitor_files_and_refuses_info_keywords(tmp_path):
    from sb3_gr2po.common.envpool_vec_env import replace_with_envpool

    fresh = zoo_vec_env("Hopper-v5", n_envs=2, seed=7, monitor_dir=str(tmp_path / "fresh"))
    replace_with_envpool(fresh).close()
    assert sorted(path.name for path in (tmp_path / "fresh").iterdir()) == ["envpool.monitor.csv"]

    stepped = zoo_vec_env("Hopper-v5", n_envs=2, seed=7, monitor_dir=str(tmp_path / "stepped"))
    stepped.reset()
    for _ in range(300):  # random actions: both envs end episodes, which their Monitors write
        stepped.step(np.random.default_rng(0).uniform(-1, 1, (2, 3)).astype(np.float32))
    with pytest.warns(UserWarning, match="holds episodes; kept"):
        replace_with_envpool(stepped).close()
    names = sorted(path.name for path in (tmp_path / "stepped").iterdir())
    assert names == ["0.monitor.csv", "1.monitor.csv", "envpool.monitor.csv"]

    logging = zoo_vec_env("Hopper-v5", n_envs=2, monitor_kwargs={"info_keywords": ("x_position",)})
    with pytest.raises(ValueError, match=r"monitor_kwargs info_keywords \('x_position',\) with EnvPool \(Hopper-v5\)"):
        replace_with_envpool(logging)


def test_replace_with_envpool_keeps_the_zoo_s_env_kwargs_and_observation_dtype():
    from sb3_gr2po.common.envpool_vec_env import replace_with_envpool

    def steps_to_first_end(venv):
        venv.reset()
        rng = np.random.default_rng(0)
        for step in range(1, 301):
            _, _, dones, _ = venv.step(rng.uniform(-1, 1, (venv.num_envs, 3)).astype(np.float32))
            if dones.any():
                return step
        return None

    falls = replace_with_envpool(zoo_vec_env("Hopper-v5", n_envs=2, seed=7))
    assert falls.observation_space.dtype == np.float64 and falls.reset().dtype == np.float64  # gymnasium's dtype
    assert steps_to_first_end(falls) is not None  # random actions: the hopper falls within 300 steps
    kept = replace_with_envpool(zoo_vec_env("Hopper-v5", n_envs=2, seed=7, env_kwargs={"terminate_when_unhealthy": False}))
    import torch as th

    # the zoo's option, and EnvPool's threads as torch's (the zoo's --num-threads), at most one per env
    assert kept.unwrapped._make_kwargs == {"terminate_when_unhealthy": False, "num_threads": min(th.get_num_threads(), 2)}
    assert steps_to_first_end(kept) is None  # the option reached EnvPool: no episode ends before its 1,000 steps


def test_replace_with_envpool_keeps_the_time_limit_refuses_wrappers_and_leaves_rendering_envs_alone():
    from sb3_contrib.common.wrappers import TimeFeatureWrapper

    from sb3_gr2po.common.envpool_vec_env import replace_with_envpool

    # gymnasium keeps max_episode_steps beside the spec's kwargs: it must reach EnvPool all the same
    short = replace_with_envpool(
        zoo_vec_env("Hopper-v5", n_envs=2, seed=7, env_kwargs={"max_episode_steps": 50, "terminate_when_unhealthy": False})
    )
    assert short.unwrapped._make_kwargs["max_episode_steps"] == 50
    short.reset()
    ends = [short.step(np.zeros((2, 3), np.float32))[2].all() for _ in range(50)]
    assert ends == [False] * 49 + [True]  # no fall (terminate_when_unhealthy off): the time limit, at step 50
    short.close()
    with pytest.raises(ValueError, match=r"Hopper-v5 is wrapped in TimeFeatureWrapper .*drop env_wrapper"):
        replace_with_envpool(zoo_vec_env("Hopper-v5", n_envs=2, wrapper_class=TimeFeatureWrapper))
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # --vec-env subproc: the wrappers live in the worker processes, and are refused all the same
    remote = make_vec_env("Hopper-v5", n_envs=2, wrapper_class=TimeFeatureWrapper, vec_env_cls=SubprocVecEnv,
                          env_kwargs={"render_mode": None})  # fmt: skip
    with pytest.raises(ValueError, match=r"Hopper-v5 is wrapped in TimeFeatureWrapper"):
        replace_with_envpool(remote)
    remote.close()
    # the zoo's enjoy/record_video re-apply the wrapper on envs that render: EnvPool cannot, gymnasium's stay
    rendering = zoo_vec_env("Hopper-v5", n_envs=1, env_kwargs={"render_mode": "rgb_array"})  # record_video's
    assert replace_with_envpool(rendering) is rendering
    rendering.close()


def test_image_observations_keep_their_dtype_and_build_a_cnn_policy():
    """Atari's uint8 frames stay uint8 (a float32 cast would use 4x the memory and make SB3's NatureCNN refuse them)."""
    env = EnvPoolVecEnv("Pong-v5", 2)
    try:
        assert env.observation_space.dtype == np.uint8 and env.reset().dtype == np.uint8
        model = GR2PO("CnnPolicy", env, n_steps=8, batch_size=16, n_epochs=1)
        assert model.rollout_buffer.observations.dtype == np.uint8
    finally:
        env.close()
    assert EnvPoolVecEnv("Pendulum-v1", 2).observation_space.dtype == np.float32  # float spaces: float32 as before


def test_envpool_async_batch_size_is_refused():
    """EnvPool's batch_size < num_envs answers a step with only some envs: the adapter would read uninitialised rows."""
    with pytest.raises(ValueError, match=r"batch_size must be num_envs \(4\), 0 or left out, got 2"):
        EnvPoolVecEnv("Pendulum-v1", 4, batch_size=2)
    assert (
        EnvPoolVecEnv("Pendulum-v1", 4, batch_size=4).num_envs == EnvPoolVecEnv("Pendulum-v1", 4, batch_size=0).num_envs == 4
    )
