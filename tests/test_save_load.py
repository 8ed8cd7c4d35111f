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
