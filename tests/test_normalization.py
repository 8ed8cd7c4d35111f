"""The actor's own observation normalisation (NormalizingFlattenExtractor): statistics, update timing, every path."""

from __future__ import annotations

import json
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.vec_env import VecNormalize

from sb3_gr2po import GR2PO
from sb3_gr2po.common.group import LOCAL_GROUP
from sb3_gr2po.common.normalization import NormalizingFlattenExtractor, RunningObservationNormalizer, policy_adds_normalizer
from sb3_gr2po.export import export_onnx, ort_session
from sb3_gr2po.gr2po.numpy_actor import NumpyGaussianActor

NORMALIZING = {"features_extractor_class": NormalizingFlattenExtractor}


def test_running_statistics_are_those_of_every_observation_seen():
    rng = np.random.default_rng(0)
    normalizer = RunningObservationNormalizer((3,))
    x = np.array([[25.0, -0.5, 3.0]], dtype=np.float32)
    # before any update: unchanged, clipped as VecNormalize clips (clip 10)
    np.testing.assert_allclose(normalizer(th.as_tensor(x)).numpy(), [[10.0, -0.5, 3.0]], rtol=1e-6)
    batches = [rng.normal([5.0, -3.0, 0.0], [1.0, 10.0, 0.1], size=(n, 3)) for n in (7, 200, 31)]  # (sizes differ)
    for batch in batches:
        normalizer.update(batch.reshape(-1, 1, 3), LOCAL_GROUP)  # any leading shape: (T, N, obs) as in the buffer
    everything = np.concatenate(batches)
    mean, var = everything.mean(axis=0), everything.var(axis=0)  # the population variance, as VecNormalize's
    assert float(normalizer.count) == 238
    np.testing.assert_allclose(normalizer.running_mean.numpy(), mean, rtol=1e-12)
    np.testing.assert_allclose(normalizer.running_var.numpy(), var, rtol=1e-12)
    expected = np.clip((x - mean) / np.sqrt(var + 1e-8), -10, 10)
    np.testing.assert_allclose(normalizer(th.as_tensor(x)).numpy(), expected, rtol=1e-5)
    with pytest.raises(ValueError, match="observations must be finite"):
        normalizer.update(np.array([[np.nan, 0.0, 0.0]]), LOCAL_GROUP)
    assert float(normalizer.count) == 238  # nothing of the bad batch went in


def test_the_extractor_refuses_what_it_cannot_normalise():
    with pytest.raises(ValueError, match=r"non-image Box observations.*use VecNormalize"):
        NormalizingFlattenExtractor(gym.spaces.Dict({"a": gym.spaces.Box(-1, 1, (2,))}))
    with pytest.raises(ValueError, match="non-image Box observations"):
        NormalizingFlattenExtractor(gym.spaces.Box(0, 255, (32, 32, 3), dtype=np.uint8))
    with pytest.raises(ValueError, match="epsilon and clip_obs must be > 0, got epsilon=1e-08, clip_obs=0"):
        NormalizingFlattenExtractor(gym.spaces.Box(-1, 1, (2,)), clip_obs=0)


class RolloutObservations(BaseCallback):
    """At each rollout's end (before its update): its observations and the statistics it was sampled under."""

    def __init__(self):
        super().__init__()
        self.rollouts: list[np.ndarray] = []
        self.counts: list[float] = []
        self.means: list[np.ndarray] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        normalizer = self.model.policy.features_extractor.normalizer
        self.rollouts.append(self.model.rollout_buffer.observations.copy())
        self.counts.append(float(normalizer.count))
        self.means.append(normalizer.mean.numpy().copy())


def test_gr2po_updates_the_statistics_after_each_update_from_that_rollout():
    env = make_vec_env("Pendulum-v1", n_envs=4, seed=0)
    model = GR2PO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, seed=0, policy_kwargs=NORMALIZING)
    spy = RolloutObservations()
    events: list[str] = []  # the order of the optimizer's steps and the statistics' updates
    normalizer = model.policy.features_extractor.normalizer
    update, step = normalizer.update, model.policy.optimizer.step
    normalizer.update = lambda *args: (events.append("update"), update(*args))[1]  # type: ignore[method-assign]
    model.policy.optimizer.step = lambda *args, **kwargs: (events.append("step"), step(*args, **kwargs))[1]
    model.learn(3 * 128, callback=spy)
    # rollout k was sampled (and scored) under the statistics of rollouts 1..k-1 only, and each update ran
    # under the statistics its rollout was sampled with: the statistics change once, after its last step
    assert spy.counts == [0.0, 128.0, 256.0]
    assert events == (["step"] * 2 * 2 + ["update"]) * 3  # 2 epochs x 2 minibatches of 64, then the statistics
    first = spy.rollouts[0].reshape(-1, 3).astype(np.float64)
    np.testing.assert_allclose(spy.means[1], first.mean(axis=0), rtol=1e-5)
    seen = np.concatenate([rollout.reshape(-1, 3) for rollout in spy.rollouts]).astype(np.float64)
    assert float(normalizer.count) == 384
    np.testing.assert_allclose(normalizer.running_mean.numpy(), seen.mean(axis=0), rtol=1e-9)
    np.testing.assert_allclose(normalizer.running_var.numpy(), seen.var(axis=0), rtol=1e-9)
    assert seen[:, 2].std() > 1.0  # the angular velocity: far from unit scale, so the test is not vacuous
    # predicting (evaluation) leaves the statistics as they are
    model.predict(env.reset(), deterministic=True)
    assert float(normalizer.count) == 384


def test_with_a_return_lookahead_each_observation_is_counted_once():
    """The last H rows of a rollout move to the next one (trained there): counted there, not twice."""
    env = make_vec_env("Pendulum-v1", n_envs=4, seed=0)
    model = GR2PO("MlpPolicy", env, n_steps=32, n_epochs=1, return_lookahead=8, seed=0, policy_kwargs=NORMALIZING)
    spy = RolloutObservations()
    model.learn(3 * 128, callback=spy)
    trained = [rollout[:32].reshape(-1, 3) for rollout in spy.rollouts]  # each update trains on the first T rows
    assert spy.counts == [0.0, 128.0, 256.0]
    np.testing.assert_array_equal(spy.rollouts[1][:8], spy.rollouts[0][32:])  # the rows carried over
    seen = np.concatenate(trained).astype(np.float64)
    normalizer = model.policy.features_extractor.normalizer
    np.testing.assert_allclose(normalizer.running_mean.numpy(), seen.mean(axis=0), rtol=1e-9)


def test_the_numpy_rollout_actor_and_onnx_normalise_as_the_policy(tmp_path):
    env = make_vec_env("Pendulum-v1", n_envs=4, seed=0)
    model = GR2PO("MlpPolicy", env, n_steps=32, n_epochs=2, seed=0, policy_kwargs=NORMALIZING)
    model.learn(256)
    normalizer = model.policy.features_extractor.normalizer
    assert normalizer.var.numpy()[2] > 2.0  # statistics far from the identity
    observations = np.random.default_rng(3).normal([0.0, 0.0, 0.0], [1.0, 1.0, 4.0], size=(9, 3)).astype(np.float32)
    # the numpy actor: mu + sigma * eps with the policy's mu (computed by torch on the raw observations)
    assert NumpyGaussianActor.supports(model.policy)
    sampled = NumpyGaussianActor(model.policy, np.random.default_rng(5)).sample(observations)
    noise = np.random.default_rng(5).standard_normal(sampled.shape, dtype=np.float32)
    with th.no_grad():
        distribution = model.policy.get_distribution(th.as_tensor(observations))
        mean, std = distribution.distribution.mean.numpy(), distribution.distribution.stddev.numpy()
    np.testing.assert_allclose(sampled, mean + std * noise, atol=1e-5)
    # without the normalisation the means would differ by far more than that
    unnormalized = model.policy.action_net(model.policy.latent_pi(th.as_tensor(observations))).detach().numpy()
    assert np.abs(unnormalized - mean).max() > 1e-2
    # ONNX: raw observation in, the policy's deterministic action out (no vecnormalize.pkl to pass)
    path = export_onnx(model, tmp_path / "actor.onnx")
    session = ort_session(path)
    normalization = json.loads(session.get_modelmeta().custom_metadata_map["normalization"])
    assert normalization == {"obs_normalization": "policy", "policy_epsilon": 1e-8, "policy_clip_obs": 10.0}
    actual = session.run(None, {"observation": observations})[0]
    np.testing.assert_allclose(actual, model.predict(observations, deterministic=True)[0], atol=1e-5)
    # save/load: the same statistics, the same actions
    model.save(tmp_path / "model.zip")
    loaded = GR2PO.load(tmp_path / "model.zip")
    loaded_normalizer = loaded.policy.features_extractor.normalizer
    assert float(loaded_normalizer.count) == float(normalizer.count) == 256
    assert th.equal(loaded_normalizer.running_var, normalizer.running_var)
    np.testing.assert_array_equal(
        loaded.predict(observations, deterministic=True)[0], model.predict(observations, deterministic=True)[0]
    )


def test_normalising_twice_is_warned_and_exported_as_both(tmp_path):
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0), norm_reward=False)
    with pytest.warns(UserWarning, match="normalised twice"):
        model = GR2PO("MlpPolicy", env, n_steps=16, policy_kwargs=NORMALIZING)
    model.save(tmp_path / "model.zip")
    loaded = GR2PO.load(tmp_path / "model.zip")  # no env: nothing to warn about yet
    loaded.set_env(env)
    with pytest.warns(UserWarning, match="normalised twice"):
        loaded.learn(32)
    # the graph applies both, VecNormalize's first: the metadata names both
    path = export_onnx(loaded, tmp_path / "actor.onnx", vec_normalize=env)
    normalization = json.loads(ort_session(path).get_modelmeta().custom_metadata_map["normalization"])
    assert normalization["obs_normalization"] == "VecNormalize+policy" and normalization["policy_clip_obs"] == 10.0
    assert normalization["clip_obs"] == env.clip_obs


@pytest.mark.skipif(not th.cuda.is_available(), reason="needs a CUDA device")
def test_the_statistics_update_on_a_cuda_device():
    normalizer = RunningObservationNormalizer((3,)).to("cuda")
    batch = np.random.default_rng(0).normal(2.0, 3.0, size=(50, 3))
    normalizer.update(batch, LOCAL_GROUP)
    np.testing.assert_allclose(normalizer.running_mean.cpu().numpy(), batch.mean(axis=0), rtol=1e-12)
    assert normalizer.mean.device.type == "cuda"


def test_normalize_observations_auto_normalises_only_where_nothing_else_does():
    """The rule of ``normalize_observations="auto"``, case by case, and what the model then holds."""
    raw = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16)  # the constructor's env-id path: no VecNormalize
    assert raw.normalize_observations is True and isinstance(raw.policy.features_extractor, NormalizingFlattenExtractor)
    assert raw.policy_kwargs["features_extractor_class"] is NormalizingFlattenExtractor  # saved with the model
    wrapped = GR2PO("MlpPolicy", VecNormalize(make_vec_env("Pendulum-v1", n_envs=2), norm_reward=False), n_steps=16)
    assert wrapped.normalize_observations is False and type(wrapped.policy.features_extractor).__name__ == "FlattenExtractor"
    rewards_only = GR2PO("MlpPolicy", VecNormalize(make_vec_env("Pendulum-v1", n_envs=2), norm_obs=False), n_steps=16)
    assert rewards_only.normalize_observations is True  # VecNormalize that leaves the observations raw
    discrete = GR2PO("MlpPolicy", "FrozenLake-v1", n_envs=2, n_steps=16)  # one-hot observations: nothing to normalise
    assert discrete.normalize_observations is False
    pinned = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, normalize_observations=False)
    assert type(pinned.policy.features_extractor).__name__ == "FlattenExtractor"
    own = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, policy_kwargs=NORMALIZING)
    assert own.normalize_observations is False  # the user's own extractor: not this option's decision
    forced = GR2PO("MlpPolicy", VecNormalize(make_vec_env("Pendulum-v1", n_envs=2)), n_steps=16, normalize_observations=True)
    assert isinstance(forced.policy.features_extractor, NormalizingFlattenExtractor)


def test_the_rule_refuses_what_true_cannot_do():
    box, image = gym.spaces.Box(-1, 1, (3,)), gym.spaces.Box(0, 255, (32, 32, 3), dtype=np.uint8)
    assert policy_adds_normalizer("auto", box, None, env_normalizes=False) is True
    assert policy_adds_normalizer("auto", image, None, env_normalizes=False) is False
    assert policy_adds_normalizer("auto", box, None, env_normalizes=False, policy_is_flat=False) is False
    assert policy_adds_normalizer(True, box, NORMALIZING, env_normalizes=True) is True  # as load() finds it
    with pytest.raises(ValueError, match=r"normalize_observations=True puts NormalizingFlattenExtractor.*=FlattenExtractor"):
        policy_adds_normalizer(True, box, {"features_extractor_class": FlattenExtractor}, env_normalizes=False)
    with pytest.raises(ValueError, match="normalize_observations=True needs MlpPolicy and a non-image Box"):
        policy_adds_normalizer(True, image, None, env_normalizes=False)
    for bad in (1, "yes", None):
        with pytest.raises(ValueError, match=r"normalize_observations must be one of \('auto', True, False\)"):
            GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, normalize_observations=bad)


def test_the_decision_is_saved_and_a_file_from_before_the_option_loads_as_it_was(tmp_path):
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, seed=0)
    model.learn(32)
    model.save(tmp_path / "auto.zip")
    # loaded beside a VecNormalize (where "auto" would decide False): the saved decision and statistics hold
    loaded = GR2PO.load(tmp_path / "auto.zip", env=VecNormalize(make_vec_env("Pendulum-v1", n_envs=2), training=False))
    assert loaded.normalize_observations is True and float(loaded.policy.features_extractor.normalizer.count) == 32
    observations = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        loaded.predict(observations, deterministic=True)[0], model.predict(observations, deterministic=True)[0]
    )
    # a file written before normalize_observations existed: no such entry, raw observations
    raw = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, normalize_observations=False)
    raw.save(tmp_path / "raw.zip")
    with zipfile.ZipFile(tmp_path / "raw.zip") as source, zipfile.ZipFile(tmp_path / "old.zip", "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "data":
                saved = json.loads(data)
                del saved["normalize_observations"]
                data = json.dumps(saved).encode()
            target.writestr(item, data)
    old = GR2PO.load(tmp_path / "old.zip", env=make_vec_env("Pendulum-v1", n_envs=2))
    assert old.normalize_observations is False and type(old.policy.features_extractor).__name__ == "FlattenExtractor"
