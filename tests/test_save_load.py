"""save/load and parameter round trips."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_gr2po import GR2PO


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
def test_save_load_identical_deterministic_actions(tmp_path, env_id):
    model = GR2PO(
        "MlpPolicy", env_id, n_envs=2, n_steps=16, batch_size=32, n_epochs=2, advantage_clip=2.5, clip_range=0.15, seed=0
    )
    model.learn(64)
    obs = np.stack([model.observation_space.sample() for _ in range(20)])
    expected, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model.zip")

    loaded = GR2PO.load(tmp_path / "model.zip")
    actions, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(actions, expected)
    assert loaded.advantage_clip == 2.5 and loaded.clip_range(1.0) == 0.15 and loaded.n_envs == 2

    # continue training from the loaded model, counting on
    loaded.set_env(make_vec_env(env_id, n_envs=2))
    loaded.learn(32, reset_num_timesteps=False)
    assert loaded.num_timesteps == 96


def test_get_set_parameters():
    a = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, batch_size=16, seed=0)
    b = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, batch_size=16, seed=1)
    assert not all(th.equal(p, q) for p, q in zip(a.policy.parameters(), b.policy.parameters(), strict=True))
    b.set_parameters(a.get_parameters())
    for p, q in zip(a.policy.parameters(), b.policy.parameters(), strict=True):
        assert th.equal(p, q)
    assert set(a.get_parameters()) == {"policy", "policy.optimizer"}


def test_policy_save_load_alone(tmp_path):
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, batch_size=16, seed=0)
    model.policy.save(tmp_path / "policy.pth")
    policy = type(model.policy).load(tmp_path / "policy.pth")
    obs = np.zeros((3, 3), np.float32)
    np.testing.assert_array_equal(policy.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


def test_a_failed_save_leaves_the_previous_file_whole(tmp_path, monkeypatch):
    import stable_baselines3.common.base_class as base_class

    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, seed=0)
    path = tmp_path / "model.zip"
    model.save(path)
    good = path.read_bytes()

    def half_written_then_fail(save_path, **kwargs):
        with open(save_path, "wb") as file:
            file.write(b"PK\x03\x04 truncated")
        raise OSError("disk full")

    monkeypatch.setattr(base_class, "save_to_zip_file", half_written_then_fail)
    with pytest.raises(OSError, match="disk full"):
        model.save(path)
    assert path.read_bytes() == good and sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]
    monkeypatch.undo()
    model.save(tmp_path / "no_suffix")  # SB3's convention: .zip is appended
    assert GR2PO.load(tmp_path / "no_suffix.zip").n_steps == 16


def test_batch_size_none_follows_the_rollout_of_the_loaded_env(tmp_path):
    """PPO users load a model into another number of envs: batch_size=None (the default) is worked out again for the
    new rollout, a number given at construction or to load() is kept and must fit it."""
    from stable_baselines3.common.env_util import make_vec_env

    def envs(n: int):
        return make_vec_env("Pendulum-v1", n_envs=n, seed=0)

    GR2PO("MlpPolicy", envs(4), n_steps=8, seed=0).save(tmp_path / "adaptive")  # 32 = the whole 8 x 4 rollout
    for n, expected in ((2, 16), (3, 24)):
        model = GR2PO.load(tmp_path / "adaptive", env=envs(n))
        model.learn(8 * n)
        assert model.batch_size == expected, n
    model = GR2PO.load(tmp_path / "adaptive", env=envs(2), batch_size=8)  # load()'s own number decides
    model.learn(16)
    assert model.batch_size == 8
    model = GR2PO.load(tmp_path / "adaptive", env=envs(3), batch_size=None)
    model.learn(24)
    assert model.batch_size == 24
    GR2PO("MlpPolicy", envs(4), n_steps=8, batch_size=16, seed=0).save(tmp_path / "fixed")
    model = GR2PO.load(tmp_path / "fixed", env=envs(2))
    model.learn(16)
    assert model.batch_size == 16  # a chosen number stays
    GR2PO("MlpPolicy", envs(4), n_steps=8, batch_size=32, seed=0).save(tmp_path / "too-big")
    with pytest.raises(ValueError, match=r"batch_size must be an integer in \[1, 16\], got 32"):
        GR2PO.load(tmp_path / "too-big", env=envs(2)).learn(16)


def test_load_refuses_a_normalize_observations_the_saved_policy_contradicts(tmp_path):
    """The file's policy decides whether it normalises; load() accepts the same value (RL Zoo's --trained-agent
    passes the yml's) or "auto", and refuses the other rather than report what the policy does not do."""
    from sb3_gr2po.common.normalization import NormalizingFlattenExtractor

    GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, normalize_observations=True).save(tmp_path / "norm")
    for asked in (True, "auto"):
        model = GR2PO.load(tmp_path / "norm", normalize_observations=asked)
        assert model.normalize_observations is True
        assert isinstance(model.policy.features_extractor, NormalizingFlattenExtractor)
    with pytest.raises(ValueError, match="normalize_observations=False contradicts the saved policy"):
        GR2PO.load(tmp_path / "norm", normalize_observations=False)
    GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, normalize_observations=False).save(tmp_path / "raw")
    with pytest.raises(ValueError, match="normalize_observations=True contradicts the saved policy"):
        GR2PO.load(tmp_path / "raw", normalize_observations=True)


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_save_writes_the_permissions_of_a_plain_open(tmp_path, umask):
    """The atomic save's temporary file must not keep mkstemp's 0600, nor need the process's umask changed."""
    import os
    import stat

    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8)
    previous = os.umask(umask)
    try:
        model.save(tmp_path / "model")
        (tmp_path / "plain").write_bytes(b"")
        assert os.umask(umask) == umask  # save left the umask as it found it
    finally:
        os.umask(previous)
    mode = stat.S_IMODE((tmp_path / "model.zip").stat().st_mode)
    assert mode == stat.S_IMODE((tmp_path / "plain").stat().st_mode) == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.zip", "plain"]  # no temporary file left behind


def test_a_batch_size_set_by_hand_after_construction_is_kept(tmp_path):
    """The None rule re-resolves only the value it chose itself: one a user assigned since is theirs."""
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=32)
    assert model.batch_size == 64
    model.batch_size = 16
    model.learn(64)
    assert model.batch_size == 16


def test_load_checks_normalize_observations_against_the_policy_it_builds(tmp_path):
    """A policy given NormalizingFlattenExtractor through policy_kwargs normalises though its option was False: load()
    compares what the policy does, and a value outside the option's is refused as at construction."""
    from sb3_gr2po.common.normalization import NormalizingFlattenExtractor

    kwargs = {"features_extractor_class": NormalizingFlattenExtractor}
    GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, normalize_observations=False, policy_kwargs=kwargs).save(
        tmp_path / "named"
    )
    assert isinstance(GR2PO.load(tmp_path / "named", normalize_observations=True).policy.features_extractor,
                      NormalizingFlattenExtractor)  # fmt: skip
    with pytest.raises(ValueError, match="normalize_observations=False contradicts the saved policy, which normalises"):
        GR2PO.load(tmp_path / "named", normalize_observations=False)
    with pytest.raises(ValueError, match=r"normalize_observations must be one of \('auto', True, False\), got 'yes'"):
        GR2PO.load(tmp_path / "named", normalize_observations="yes")
