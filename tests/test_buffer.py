"""The group-return buffer against the naive reference in ``reference.py``."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from reference import (
    reference_clip,
    reference_gae_constant_baseline,
    reference_gae_index_baseline,
    reference_returns,
    reference_zscores,
)
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

from sb3_gr2po import GR2PO
from sb3_gr2po.common.buffers import GroupReturnRolloutBuffer

N_STEPS, N_ENVS = 13, 5


def fill(buffer, rewards, episode_starts):
    obs = np.zeros((N_ENVS, 3), np.float32)
    for t in range(N_STEPS):
        buffer.add(obs, np.zeros((N_ENVS, 2), np.float32), rewards[t], episode_starts[t])


def make_buffer(**kwargs):
    return GroupReturnRolloutBuffer(
        N_STEPS, spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), device="cpu", n_envs=N_ENVS, **kwargs
    )


def random_rollout(seed, end_probability=0.15):
    rng = np.random.default_rng(seed)
    rewards = rng.normal(size=(N_STEPS, N_ENVS)).astype(np.float32) * 3 + 1
    episode_starts = (rng.random((N_STEPS, N_ENVS)) < end_probability).astype(np.float32)
    episode_starts[0] = 1.0
    return rewards, episode_starts


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("gamma", [0.0, 0.9, 0.99, 1.0])
def test_returns_and_advantages_match_reference(seed, gamma):
    rewards, starts = random_rollout(seed)
    assert starts[1:].sum() > 0, "the rollout must contain episode ends"
    buffer = make_buffer(gamma=gamma, advantage_clip=1.5, normalize_eps=1e-8)
    fill(buffer, rewards, starts)
    buffer.compute_returns_and_advantage()

    expected_returns = reference_returns(rewards.tolist(), starts.tolist(), gamma)
    np.testing.assert_allclose(buffer.returns, expected_returns, rtol=1e-5, atol=1e-5)
    zscores = np.asarray(reference_zscores(expected_returns, 1e-8))
    np.testing.assert_allclose(buffer.advantages, reference_clip(zscores.tolist(), 1.5), rtol=1e-4, atol=1e-5)
    assert np.abs(buffer.advantages).max() <= 1.5
    # what the logger reports of them: the truncated fraction, σ_t and the mean return
    returns = np.asarray(expected_returns)
    assert buffer.advantage_clip_fraction == pytest.approx(np.mean(np.abs(zscores) > 1.5), abs=1e-12)
    np.testing.assert_allclose(buffer.return_std, returns.std(axis=1, ddof=1), rtol=1e-5, atol=1e-5)
    assert buffer.return_mean == pytest.approx(returns.mean(), rel=1e-5, abs=1e-5)


def test_hand_computed_small_case():
    """Two envs, three steps, one reset in env 1 after step 0: values worked out by hand."""
    buffer = GroupReturnRolloutBuffer(
        3, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), device="cpu", n_envs=2, gamma=0.5, advantage_clip=None
    )
    rewards = np.array([[1.0, 2.0], [1.0, 4.0], [1.0, 8.0]], np.float32)
    starts = np.array([[1, 1], [0, 1], [0, 0]], np.float32)
    for t in range(3):
        buffer.add(np.zeros((2, 1), np.float32), np.zeros((2, 1), np.float32), rewards[t], starts[t])
    buffer.compute_returns_and_advantage()
    # env 0: G2 = 1, G1 = 1 + .5 = 1.5, G0 = 1 + .75 = 1.75
    # env 1: G2 = 8, G1 = 4 + 4 = 8, G0 = 2 (the reset before step 1 masks it)
    np.testing.assert_allclose(buffer.returns, [[1.75, 2.0], [1.5, 8.0], [1.0, 8.0]])
    # two samples: z = ±(d/2) / (|d|/sqrt(2)) = ±1/sqrt(2)
    z = 1 / np.sqrt(2)
    np.testing.assert_allclose(buffer.advantages, [[-z, z], [-z, z], [-z, z]], rtol=1e-6)


def test_hand_computed_three_envs_with_a_large_delta():
    """Three envs, two steps, δ = 0.5 (large against σ, so its place in eq. (5) shows), env 2 resets before step 1.
    Worked by hand; dropping δ, sqrt(var + δ) or max(σ, δ) in place of σ + δ, or ddof=0 all give other numbers."""
    buffer = GroupReturnRolloutBuffer(
        2, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), device="cpu", n_envs=3, gamma=0.5, normalize_eps=0.5,
        advantage_clip=0.9,
    )  # fmt: skip
    rewards = np.array([[1.0, 2.0, 6.0], [2.0, 0.0, 4.0]], np.float32)
    starts = np.array([[1, 1, 1], [0, 0, 1]], np.float32)
    for t in range(2):
        buffer.add(np.zeros((3, 1), np.float32), np.zeros((3, 1), np.float32), rewards[t], starts[t])
    buffer.compute_returns_and_advantage()
    # G1 = r1 = [2, 0, 4]; G0 = [1 + .5 * 2, 2 + .5 * 0, 6 (masked)] = [2, 2, 6]
    np.testing.assert_allclose(buffer.returns, [[2.0, 2.0, 6.0], [2.0, 0.0, 4.0]])
    # t = 0: mean 10/3, deviations [-4/3, -4/3, 8/3], sample variance (16 + 16 + 64) / 9 / 2 = 16/3, σ0 = 4/sqrt(3)
    # t = 1: mean 2, deviations [0, -2, 2], sample variance 8 / 2 = 4, σ1 = 2
    sigma0, sigma1 = 4 / np.sqrt(3), 2.0
    np.testing.assert_allclose(buffer.return_std, [sigma0, sigma1], rtol=1e-6)
    z0 = np.array([-4 / 3, -4 / 3, 8 / 3]) / (sigma0 + 0.5)  # [-0.4746, -0.4746, 0.9492]: the last one truncated
    z1 = np.array([0.0, -2.0, 2.0]) / (sigma1 + 0.5)  # [0, -0.8, 0.8]
    np.testing.assert_allclose(buffer.advantages, [[z0[0], z0[1], 0.9], [z1[0], z1[1], z1[2]]], rtol=1e-6)
    assert z0[2] > 0.9  # the truncation at c = 0.9 bit


def test_flat_group_gives_zero_finite_advantages():
    rewards = np.full((N_STEPS, N_ENVS), 0.1, np.float32)
    starts = np.zeros((N_STEPS, N_ENVS), np.float32)
    buffer = make_buffer(gamma=0.99)
    fill(buffer, rewards, starts)
    buffer.compute_returns_and_advantage()
    assert np.all(np.isfinite(buffer.advantages))
    assert np.all(buffer.advantages == 0.0)
    assert np.all(buffer.return_std == 0.0)


def test_a_flat_group_is_exactly_zero_not_its_rounding_residue():
    """float64 0.1 thrice has a mean of 0.10000000000000002, so x - mean is -1.4e-17 and the z-score -1.4e-9
    without the flat-group rule; the rule makes it exactly 0 (the buffer's float32 returns cannot show this)."""
    from sb3_gr2po.common.advantages import group_zscore

    values = np.full((4, 3), 0.1)
    assert values[0, 0] - values[0].mean() != 0.0  # the residue the rule removes is there
    values[2] = [0.1, 0.2, 0.4]  # one non-flat index keeps its z-scores
    zscores, std = group_zscore(values, 1e-8)
    assert np.all(zscores[[0, 1, 3]] == 0.0)
    expected = (values[2] - values[2].mean()) / (values[2].std(ddof=1) + 1e-8)
    np.testing.assert_allclose(zscores[2], expected, rtol=1e-12)
    np.testing.assert_allclose(std[2], values[2].std(ddof=1), rtol=1e-12)


def test_reward_estimator_zscores_immediate_rewards():
    rewards, starts = random_rollout(7)
    buffer = make_buffer(advantage_estimator="reward", advantage_clip=None)
    fill(buffer, rewards, starts)
    buffer.compute_returns_and_advantage()
    np.testing.assert_allclose(buffer.advantages, reference_zscores(rewards.tolist(), 1e-8), rtol=1e-4, atol=1e-5)
    # returns still hold the MC return, whatever the estimator
    np.testing.assert_allclose(buffer.returns, reference_returns(rewards.tolist(), starts.tolist(), 0.99), rtol=1e-5)


def gae_advantages(estimator: str, gae_lambda: float, seed: int):
    """The buffer's z-scored GAE-variant advantages for one random rollout (gamma 0.9, no truncation)."""
    rewards, starts = random_rollout(seed)
    buffer = make_buffer(advantage_estimator=estimator, gae_lambda=gae_lambda, gamma=0.9, advantage_clip=None)
    fill(buffer, rewards, starts)
    buffer.compute_returns_and_advantage()
    return buffer.advantages, rewards.tolist(), starts.tolist()


@pytest.mark.parametrize("gae_lambda", [0.0, 0.95, 1.0])
@pytest.mark.parametrize(
    "estimator, reference",
    [("gae_group", reference_gae_constant_baseline), ("gae_group_index", reference_gae_index_baseline)],
)
def test_gae_variant_estimators_match_reference(estimator, reference, gae_lambda):
    advantages, rewards, starts = gae_advantages(estimator, gae_lambda, seed=3)
    expected = reference_zscores(reference(rewards, starts, 0.9, gae_lambda), 1e-8)
    np.testing.assert_allclose(advantages, expected, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("gae_lambda", [0.0, 0.95, 1.0])
def test_the_two_gae_readings_differ_below_lambda_one(gae_lambda):
    # The two readings of the paper's GAE variant differ for λ < 1 (a constant baseline is not the
    # per-index mean); at λ = 1 both are G_t minus a per-index constant, which the z-score removes: GR2PO.
    constant, rewards, starts = gae_advantages("gae_group", gae_lambda, seed=4)
    index, _, _ = gae_advantages("gae_group_index", gae_lambda, seed=4)
    if gae_lambda < 1.0:
        assert np.abs(constant - index).max() > 1e-3
    else:
        gr2po = reference_zscores(reference_returns(rewards, starts, 0.9), 1e-8)
        np.testing.assert_allclose(index, gr2po, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(constant, gr2po, rtol=1e-4, atol=1e-4)


def test_unknown_estimator_and_single_env_refused():
    with pytest.raises(ValueError, match="advantage_estimator"):
        make_buffer(advantage_estimator="td")
    with pytest.raises(ValueError, match="n_envs"):
        GroupReturnRolloutBuffer(4, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), n_envs=1)


class ShortEpisodes(gym.Wrapper):
    """Episodes of random length 3-9 (terminated or truncated), so a rollout holds many ends."""

    def __init__(self, env):
        super().__init__(env)
        self._left = 0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._left = int(self.np_random.integers(3, 10))
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._left -= 1
        if self._left <= 0:
            if self.np_random.random() < 0.5:
                terminated = True
            else:
                truncated = True
        return obs, reward, terminated, truncated, info


class Snapshot(BaseCallback):
    """Copies the buffer fields at ``on_rollout_end`` (what a user callback sees)."""

    def __init__(self):
        super().__init__()
        self.snapshots = []

    def _on_step(self):
        return True

    def _on_rollout_end(self):
        b = self.model.rollout_buffer
        self.snapshots.append(
            {
                k: getattr(b, k).copy()
                for k in ("rewards", "episode_starts", "returns", "advantages", "log_probs", "observations", "actions")
            }
        )


def test_real_rollout_with_episode_ends_matches_reference():
    env = make_vec_env("Pendulum-v1", n_envs=6, seed=3, wrapper_class=ShortEpisodes)
    model = GR2PO("MlpPolicy", env, n_steps=40, batch_size=60, n_epochs=1, gamma=0.97, advantage_clip=1.0, seed=3)
    snapshot = Snapshot()
    model.learn(240 * 2, callback=snapshot)
    assert len(snapshot.snapshots) == 2
    for snap in snapshot.snapshots:
        assert snap["returns"].shape == (40, 6) and snap["advantages"].shape == (40, 6)
        assert snap["episode_starts"][1:].sum() > 10
        expected_returns = reference_returns(snap["rewards"].tolist(), snap["episode_starts"].tolist(), 0.97)
        np.testing.assert_allclose(snap["returns"], expected_returns, rtol=1e-5, atol=1e-4)
        zscores = np.asarray(reference_zscores(expected_returns, 1e-8))
        assert np.sum(np.abs(zscores) > 1.0) >= 10  # the truncation at c = 1 bites (N = 6 bounds |z| by 5/sqrt(6))
        np.testing.assert_allclose(snap["advantages"], reference_clip(zscores.tolist(), 1.0), rtol=1e-4, atol=1e-4)
        # the stored log-probs are the behaviour policy's (checked against SB3's distribution below)
        assert np.all(np.isfinite(snap["log_probs"])) and np.all(snap["log_probs"] != 0)


def test_stored_log_probs_are_the_rollout_policy():
    env = make_vec_env("Pendulum-v1", n_envs=4, seed=0)
    model = GR2PO("MlpPolicy", env, n_steps=16, batch_size=64, n_epochs=1, seed=0)
    model.learn(64)  # one rollout, one update: recompute log-probs with the *old* weights
    snapshot = Snapshot()
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    model.learn(64, callback=snapshot, reset_num_timesteps=False)
    model.policy.load_state_dict(before)
    import torch as th

    snap = snapshot.snapshots[0]
    obs = th.as_tensor(snap["observations"].reshape(64, -1))
    actions = th.as_tensor(snap["actions"].reshape(64, -1))
    with th.no_grad():
        expected = model.policy.get_distribution(obs).log_prob(actions).numpy()
    np.testing.assert_allclose(snap["log_probs"].reshape(-1), expected, rtol=1e-5, atol=1e-5)


def test_the_rollout_is_flattened_once(monkeypatch):
    """One float32 copy of the observations per rollout: the log-prob pass and the minibatches share it."""
    from sb3_gr2po import GR2PO
    from sb3_gr2po.common.buffers import GroupReturnRolloutBuffer

    calls = []
    original = GroupReturnRolloutBuffer._flat_observations
    monkeypatch.setattr(GroupReturnRolloutBuffer, "_flat_observations", lambda self: calls.append(1) or original(self))
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, n_epochs=3)
    model.learn(64)  # 2 rollouts, 3 epochs each
    assert len(calls) == 2
    # the minibatches' advantages are this rollout's, eqs. (4)-(6) of its returns (not the buffer's array read back)
    buffer = model.rollout_buffer
    expected = reference_clip(reference_zscores(buffer.returns.tolist(), model.normalize_eps), model.advantage_clip)
    np.testing.assert_allclose(
        buffer.flat_tensors().advantages.numpy(), np.asarray(expected).reshape(-1), rtol=1e-4, atol=1e-5
    )


def _reference_by_episode_step(values, starts, steps_before):
    """Hand computation: group every transition with those at the same step of their episodes."""
    n_steps, n_envs = values.shape
    steps = np.zeros((n_steps, n_envs), dtype=int)
    for i in range(n_envs):
        previous = steps_before[i]
        for t in range(n_steps):
            previous = 0 if starts[t, i] > 0.5 else previous + 1
            steps[t, i] = previous
    out = np.zeros((n_steps, n_envs))
    for key in np.unique(steps):
        members = [(t, i) for t in range(n_steps) for i in range(n_envs) if steps[t, i] == key]
        group = np.array([values[t, i] for t, i in members])
        if len(group) < 2 or group.max() == group.min():
            continue
        mean, std = group.mean(), group.std(ddof=1)
        for t, i in members:
            out[t, i] = (values[t, i] - mean) / (std + 1e-8)
    return out, steps


def test_group_by_episode_step_matches_a_hand_computation_across_rollouts():
    from sb3_gr2po.common.advantages import discounted_returns, episode_ends_from_starts

    buffer = make_buffer(group_by="episode_step", advantage_clip=None, gamma=0.9)
    steps_before = np.full(buffer.n_envs, -1)
    for seed in (5, 6):  # the second rollout continues the episodes of the first
        rewards, starts = random_rollout(seed)
        if seed == 6:
            starts[0] = 0.0  # no reset at the rollout boundary: the step counts carry over
        buffer.reset()
        fill(buffer, rewards, starts)
        buffer.compute_returns_and_advantage()
        returns = discounted_returns(rewards.astype(np.float64), episode_ends_from_starts(starts), 0.9)
        expected, steps = _reference_by_episode_step(returns, starts, steps_before)
        np.testing.assert_allclose(buffer.advantages, expected, rtol=1e-5, atol=1e-5)
        if seed == 6:
            assert (steps[0] >= 1).all()  # the episodes carried over: their step counts went on
        steps_before = steps[-1]
    # not the rollout-index grouping
    by_index = make_buffer(advantage_clip=None, gamma=0.9)
    fill(by_index, rewards, starts)
    by_index.compute_returns_and_advantage()
    assert np.abs(by_index.advantages - buffer.advantages).max() > 0.1


def test_episode_step_groups_cost_the_keys_not_the_longest_episode():
    """Keys a trillion steps into an episode (an env without a time limit), alone or beside an env that just reset,
    give the same z-scores as keys near 0; counted from 0, the per-key arrays would need terabytes."""
    from sb3_gr2po.common.advantages import zscore_by_key

    rng = np.random.default_rng(3)
    values, keys = rng.normal(size=(6, 4)), rng.integers(0, 3, size=(6, 4))
    near_zero = zscore_by_key(values, keys, 1e-8)
    np.testing.assert_allclose(zscore_by_key(values, keys + 10**12, 1e-8), near_zero, rtol=0, atol=0)
    far = keys.copy()
    far[:, 2:] += 10**12  # two envs deep into their episodes, two near their starts: no key is shared across them
    apart = np.concatenate(
        [zscore_by_key(values[:, :2], keys[:, :2], 1e-8), zscore_by_key(values[:, 2:], keys[:, 2:], 1e-8)], 1
    )
    np.testing.assert_allclose(zscore_by_key(values, far, 1e-8), apart, rtol=0, atol=0)
    reference, _ = _reference_by_episode_step(values, np.zeros((6, 4)), np.zeros(4, dtype=int))  # one group per step
    np.testing.assert_allclose(zscore_by_key(values, np.tile(np.arange(6)[:, None], (1, 4)) + 10**12, 1e-8), reference)
    assert np.abs(near_zero).max() > 0.5  # not a flat case


def test_return_lookahead_trains_each_transition_once_with_completed_returns():
    """T = 4, H = 2, N = 5 over a stream of 14 steps: rollout 1 collects stream rows 0-5 and trains on
    0-3; rollout 2 carries 4-5, collects 6-9, trains on 4-7; rollout 3 trains on 8-11. A trained row's
    return is the reference return of the stream cut at the rollout's last row (at least H ahead)."""
    steps, lookahead, gamma = 4, 2, 0.9
    rng = np.random.default_rng(11)
    rewards = rng.normal(size=(14, N_ENVS)).astype(np.float32)
    starts = (rng.random((14, N_ENVS)) < 0.2).astype(np.float32)
    starts[0] = 1.0
    observations = np.arange(14 * N_ENVS * 3, dtype=np.float32).reshape(14, N_ENVS, 3)  # row-identifying
    buffer = GroupReturnRolloutBuffer(
        steps, spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), device="cpu", n_envs=N_ENVS, gamma=gamma,
        advantage_clip=None, return_lookahead=lookahead,
    )  # fmt: skip
    stream_row, trained = 0, []
    for rollout in range(3):
        to_collect = buffer.start_rollout()
        assert to_collect == (steps + lookahead if rollout == 0 else steps)
        first = stream_row - (lookahead if rollout else 0)  # the stream row the buffer's row 0 holds
        assert buffer.first_new_row == (lookahead if rollout else 0)
        for _ in range(to_collect):
            buffer.add(observations[stream_row], np.zeros((N_ENVS, 2), np.float32), rewards[stream_row], starts[stream_row])
            stream_row += 1
        log_probs = np.full((to_collect, N_ENVS), -float(rollout + 1), np.float32)
        buffer.set_log_probs(th.as_tensor(log_probs.reshape(-1)))
        buffer.compute_returns_and_advantage()
        window = slice(first, stream_row)
        expected_returns = np.asarray(reference_returns(rewards[window].tolist(), starts[window].tolist(), gamma))
        np.testing.assert_allclose(buffer.returns, expected_returns, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(buffer.advantages, reference_zscores(expected_returns.tolist(), 1e-8), rtol=1e-4, atol=1e-5)
        if rollout:  # the carried rows keep the log-probabilities of the policy that collected them
            np.testing.assert_array_equal(buffer.log_probs[:lookahead], -float(rollout))
        (batch,) = list(buffer.get(batch_size=None))
        assert batch.observations.shape[0] == steps * N_ENVS
        trained.append(np.unique(batch.observations[:, 0].numpy() // (N_ENVS * 3)))
    np.testing.assert_array_equal(np.concatenate(trained), np.arange(12))  # stream rows 0-11, each once
    with pytest.raises(ValueError, match=r"return_lookahead must be in \[0, n_steps=4\], got 5"):
        GroupReturnRolloutBuffer(4, spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), n_envs=2, return_lookahead=5)


def test_return_lookahead_in_learn_collects_the_extra_steps_once_and_saves(tmp_path):
    """GR2PO with H = 4, T = 8, N = 2: 24 transitions in the first rollout, 16 in each after; it survives save/load."""
    env = make_vec_env("Pendulum-v1", n_envs=2, seed=0)
    model = GR2PO("MlpPolicy", env, n_steps=8, batch_size=8, n_epochs=1, return_lookahead=4, seed=0)
    counts = []

    class Count(BaseCallback):
        def _on_rollout_end(self) -> None:
            counts.append(self.model.num_timesteps)

        def _on_step(self) -> bool:
            return True

    model.learn(56, callback=Count())
    assert counts == [24, 40, 56]
    counts.clear()
    model.learn(32, callback=Count(), reset_num_timesteps=False)  # the same episodes go on: rows still carried
    assert counts == [72, 88]
    counts.clear()
    model.learn(24, callback=Count())  # the envs are reset: nothing carried across, H extra steps again
    assert counts == [24]
    assert model.rollout_buffer.buffer_size == 12 and model.rollout_buffer.trained_steps == 8
    model.save(tmp_path / "model")
    loaded = GR2PO.load(tmp_path / "model", env=env)
    assert loaded.return_lookahead == 4 and loaded.rollout_buffer.buffer_size == 12
    # the carried rows are not saved: the loaded model's envs start new episodes, which they could not continue,
    # so its first rollout collects the H extra steps again (as after any reset), carrying nothing stale
    counts.clear()
    loaded.learn(40, callback=Count(), reset_num_timesteps=False)
    assert counts == [24 + 24, 24 + 40]  # from the 24 it was saved at: 24 (16 + H * N), then 16


def test_state_values_are_subtracted_before_the_group_statistics():
    rewards, starts = random_rollout(8)
    returns = np.asarray(reference_returns(rewards.tolist(), starts.tolist(), 0.99))
    rng = np.random.default_rng(0)
    values = rng.normal(size=returns.shape) * 2.0
    buffer = make_buffer(advantage_clip=None)
    fill(buffer, rewards, starts)
    buffer.compute_returns_and_advantage(state_values=values)
    np.testing.assert_allclose(buffer.advantages, reference_zscores((returns - values).tolist(), 1e-8), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(buffer.returns, returns, rtol=1e-5, atol=1e-5)  # the returns stay the MC returns
    assert buffer.baseline_explained_variance == pytest.approx(1 - np.var(returns - values) / np.var(returns), rel=1e-4)
    # a baseline of the rollout index alone is what the per-index mean already removes: nothing changes
    plain = make_buffer(advantage_clip=None)
    fill(plain, rewards, starts)
    plain.compute_returns_and_advantage()
    index_only = make_buffer(advantage_clip=None)
    fill(index_only, rewards, starts)
    index_only.compute_returns_and_advantage(state_values=np.broadcast_to(rng.normal(size=(N_STEPS, 1)) * 50, returns.shape))
    np.testing.assert_allclose(index_only.advantages, plain.advantages, atol=1e-5)
    # a baseline that predicts every return leaves nothing to score
    exact = make_buffer(advantage_clip=None)
    fill(exact, rewards, starts)
    exact_returns = buffer.returns.astype(np.float64)
    exact.compute_returns_and_advantage(state_values=exact_returns)
    assert np.all(exact.advantages == 0.0) and exact_returns.std() > 1.0
    with pytest.raises(ValueError, match="state_values need advantage_estimator in \\('return', 'gae_state'\\)"):
        reward_buffer = make_buffer(advantage_estimator="reward")
        fill(reward_buffer, rewards, starts)
        reward_buffer.compute_returns_and_advantage(state_values=values)


def test_state_baseline_regressor_fits_and_keeps_exact_running_statistics():
    from sb3_gr2po.common.baselines import StateBaseline

    th.manual_seed(0)
    rng = np.random.default_rng(0)
    observations = rng.uniform(-2, 2, size=(64, 32, 3)).astype(np.float32)
    targets = 40.0 + 15.0 * np.sin(observations[..., 0]) * np.cos(observations[..., 1])  # far from N(0, 1)
    baseline = StateBaseline(3, learning_rate=3e-3)
    inputs = StateBaseline.features(observations)
    assert inputs.shape == (64 * 32, 4)
    np.testing.assert_allclose(inputs[:32, 3].numpy(), 0.0)  # row-major (t, i): t / T is the last input
    np.testing.assert_allclose(inputs[-32:, 3].numpy(), 63 / 64)
    # before any fit there is no earlier rollout to predict from: zeros, not the untrained net's noise
    np.testing.assert_array_equal(baseline.predict(inputs), np.zeros(64 * 32))
    before = np.mean((baseline.predict(inputs) - targets.reshape(-1)) ** 2)
    first, second = targets[:32].reshape(-1), targets[32:].reshape(-1)
    for _ in range(30):
        baseline.fit(inputs[: 32 * 32], first, batch_size=256, n_epochs=1)
        baseline.fit(inputs[32 * 32 :], second, batch_size=256, n_epochs=1)
    seen = np.concatenate([first, second] * 30)
    statistics = baseline.return_statistics
    assert float(statistics.mean) == pytest.approx(seen.mean(), rel=1e-9)
    assert float(statistics.var) == pytest.approx(seen.var(), rel=1e-6)
    assert statistics.count == seen.size
    after = np.mean((baseline.predict(inputs) - targets.reshape(-1)) ** 2)
    assert after < 0.1 * np.var(targets) < before
    # the statistics travel in the state dict: a fresh regressor given it predicts the same returns
    fresh = StateBaseline(3)
    assert np.abs(fresh.predict(inputs) - baseline.predict(inputs)).max() > 1.0
    fresh.load_state_dict(baseline.state_dict())
    np.testing.assert_allclose(fresh.predict(inputs), baseline.predict(inputs), rtol=1e-12)
    assert fresh.return_statistics.count == seen.size


def test_state_baseline_scores_a_rollout_with_the_regressor_of_before_it(tmp_path):
    """The advantages are the z-scores of G - V(s) with V as it was before this rollout's fit; then V is fitted."""
    from sb3_gr2po.common.baselines import StateBaseline

    env = make_vec_env("Pendulum-v1", n_envs=4, seed=0)
    model = GR2PO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, state_baseline=True, advantage_clip=None, seed=0)
    seen = []

    class Check(BaseCallback):
        def _on_rollout_end(self) -> None:
            buffer = self.model.rollout_buffer
            values = self.model.baseline.predict(StateBaseline.features(buffer.observations)).reshape(buffer.returns.shape)
            expected = reference_zscores((buffer.returns.astype(np.float64) - values).tolist(), 1e-8)
            np.testing.assert_allclose(buffer.advantages, expected, rtol=1e-4, atol=1e-4)
            seen.append(values)

        def _on_step(self) -> bool:
            return True

    model.learn(3 * 32 * 4, callback=Check())
    assert len(seen) == 3 and np.abs(seen[1] - seen[0]).max() > 1e-3  # fitted between rollouts
    np.testing.assert_array_equal(seen[0], 0.0)  # the first rollout, before any fit: the paper's z-scores
    probe = th.randn(7, 4)
    model.save(tmp_path / "model")
    loaded = GR2PO.load(tmp_path / "model", env=env)
    assert loaded.state_baseline and loaded.baseline is not model.baseline
    np.testing.assert_allclose(loaded.baseline.predict(probe), model.baseline.predict(probe))
    assert loaded.baseline.return_statistics.count == model.baseline.return_statistics.count == 3 * 32 * 4
    assert loaded.baseline.optimizer.state_dict()["state"]  # Adam's moments came back too


@pytest.mark.parametrize("gae_lambda", [0.0, 0.9, 1.0])
def test_gae_state_estimator_is_gae_with_the_state_values(gae_lambda):
    """GAE(λ) by hand with V_t = the given state values (zero tail: V_T = 0, A_T = 0), then z-scored per index."""
    rewards, starts = random_rollout(9)
    values = np.random.default_rng(1).normal(size=rewards.shape) * 2.0
    buffer = make_buffer(advantage_estimator="gae_state", gae_lambda=gae_lambda, gamma=0.9, advantage_clip=None)
    fill(buffer, rewards, starts)
    buffer.compute_returns_and_advantage(state_values=values)
    gae = np.zeros(rewards.shape)
    for i in range(N_ENVS):
        advantage = 0.0
        for t in reversed(range(N_STEPS)):
            ends = starts[t + 1, i] if t + 1 < N_STEPS else 0.0
            next_value = values[t + 1, i] if t + 1 < N_STEPS else 0.0
            delta = rewards[t, i] + 0.9 * (1 - ends) * next_value - values[t, i]
            advantage = delta + 0.9 * gae_lambda * (1 - ends) * advantage
            gae[t, i] = advantage
    np.testing.assert_allclose(buffer.advantages, reference_zscores(gae.tolist(), 1e-8), rtol=1e-4, atol=1e-4)
    if gae_lambda == 1.0:  # λ = 1 telescopes to G_t - V(s_t): the "return" estimator with the same values
        as_return = make_buffer(gamma=0.9, advantage_clip=None)
        fill(as_return, rewards, starts)
        as_return.compute_returns_and_advantage(state_values=values)
        np.testing.assert_allclose(buffer.advantages, as_return.advantages, rtol=1e-4, atol=1e-4)
    with pytest.raises(ValueError, match="needs state_values"):
        fill(without := make_buffer(advantage_estimator="gae_state"), rewards, starts)
        without.compute_returns_and_advantage()


def test_group_by_rollout_is_one_zscore_over_the_whole_rollout():
    rewards, starts = random_rollout(12)
    buffer = make_buffer(group_by="rollout", advantage_clip=None, gamma=0.9)
    fill(buffer, rewards, starts)
    buffer.compute_returns_and_advantage()
    returns = np.asarray(reference_returns(rewards.tolist(), starts.tolist(), 0.9))
    expected = (returns - returns.mean()) / (returns.std(ddof=1) + 1e-8)  # one mean and sample std for all T * N
    np.testing.assert_allclose(buffer.advantages, expected, rtol=1e-5, atol=1e-5)
    by_index = make_buffer(advantage_clip=None, gamma=0.9)
    fill(by_index, rewards, starts)
    by_index.compute_returns_and_advantage()
    assert np.abs(by_index.advantages - buffer.advantages).max() > 0.1
