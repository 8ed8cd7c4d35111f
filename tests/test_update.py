"""
train() against a hand computation of eqs. (6)-(8): loss, gradient step, clipping, entropy, KL stop, logs.

The reference (tests/reference.py) uses torch.distributions.Normal and plain SGD, so a wrong sign, a
missing clip, an entropy summed instead of averaged, a KL stop after the step instead of before it, or
a KL logged as the mean over epochs each move the weights or the log away from it.
"""

from __future__ import annotations

import copy

import pytest
import torch as th
from envs import ShapedBoxEnv
from reference import reference_gaussian_update
from stable_baselines3.common.env_util import make_vec_env

from sb3_gr2po import GR2PO

N_ENVS, N_STEPS = 4, 20
LR = 0.5  # large on purpose: the second epoch's ratios leave [1 - ε, 1 + ε], so clipping matters


def _one_update(**kwargs):
    """One rollout and one update with full-batch epochs of plain SGD; returns the model and its θ0 policy."""
    model = GR2PO(
        "MlpPolicy",
        make_vec_env(ShapedBoxEnv, n_envs=N_ENVS, seed=0),
        n_steps=N_STEPS,
        learning_rate=LR,
        max_grad_norm=1e9,  # no gradient clipping
        policy_kwargs=dict(net_arch=[8], optimizer_class=th.optim.SGD, optimizer_kwargs={}),
        seed=0,
        # the reference's settings unless a test names its own (the constructor's are 0.0065 and 0.1); one minibatch
        # per epoch: the order of samples cannot matter
        **{"ent_coef": 0.0, "target_kl": None, "batch_size": N_ENVS * N_STEPS, **kwargs},
    )
    initial = copy.deepcopy(model.policy)
    model.learn(N_ENVS * N_STEPS)
    return model, initial


def _rollout(model):
    buffer = model.rollout_buffer
    size = N_ENVS * N_STEPS
    observations = th.as_tensor(buffer.observations.reshape(size, -1), dtype=th.float32)
    actions = th.as_tensor(buffer.actions.reshape(size, -1), dtype=th.float32)
    advantages = th.as_tensor(buffer.advantages.reshape(size), dtype=th.float32)
    return observations, actions, advantages


@pytest.mark.parametrize(
    "clip_range,ent_coef", [(0.2, 0.0), (None, 0.0), (0.2, 0.1)], ids=["clipped", "no-clipping", "entropy-bonus"]
)
def test_update_matches_the_hand_computed_sgd_steps(clip_range, ent_coef):
    model, initial = _one_update(n_epochs=3, clip_range=clip_range, ent_coef=ent_coef)
    observations, actions, advantages = _rollout(model)
    expected, kls = reference_gaussian_update(
        initial, observations, actions, advantages, lr=LR, n_epochs=3, clip_range=clip_range, ent_coef=ent_coef, target_kl=None
    )
    for name, param in model.policy.named_parameters():
        th.testing.assert_close(param.detach(), expected[name], atol=2e-5, rtol=1e-4, msg=name)
    # train/approx_kl is the last epoch's (SB3 PPO resets it each epoch), not the mean over epochs
    assert model.logger.name_to_value["train/approx_kl"] == pytest.approx(kls[-1], rel=1e-3, abs=1e-7)
    assert kls[-1] > 0 and kls[0] == pytest.approx(0.0, abs=1e-6)
    # one full-batch step per epoch, none stopped
    assert model.last_update_gradient_steps == 3 and model.logger.name_to_value["train/gradient_steps"] == 3


def test_clipping_changes_the_step():
    """The two cases above must differ, or the clipped test would pass with the clip ignored."""
    clipped, _ = _one_update(n_epochs=3, clip_range=0.2)
    unclipped, _ = _one_update(n_epochs=3, clip_range=None)
    assert clipped.logger.name_to_value["train/clip_fraction"] > 0.05
    assert not th.allclose(clipped.policy.log_std, unclipped.policy.log_std, atol=1e-4)


def test_kl_early_stop_skips_the_step_of_the_epoch_that_crosses():
    free, initial = _one_update(n_epochs=3, clip_range=0.2)
    _, kls = reference_gaussian_update(
        initial, *_rollout(free), lr=LR, n_epochs=3, clip_range=0.2, ent_coef=0.0, target_kl=None
    )
    target_kl = kls[1] / 1.5 * 0.999  # epoch 2's KL just crosses 1.5 * target_kl: one step only
    model, initial = _one_update(n_epochs=3, clip_range=0.2, target_kl=target_kl)  # same seed: same rollout
    expected, stopped_kls = reference_gaussian_update(
        initial, *_rollout(model), lr=LR, n_epochs=3, clip_range=0.2, ent_coef=0.0, target_kl=target_kl
    )
    assert len(stopped_kls) == 2  # epoch 1 stepped, epoch 2 stopped before its step
    for name, param in model.policy.named_parameters():
        th.testing.assert_close(param.detach(), expected[name], atol=2e-5, rtol=1e-4, msg=name)
    assert model._n_updates == 2  # SB3's count of epochs begun
    assert model.last_update_gradient_steps == 1 and model.logger.name_to_value["train/gradient_steps"] == 1


def test_gradient_steps_count_every_minibatch_of_every_epoch():
    """4 minibatches x 2 epochs: 8 optimizer steps (a count of epochs, or of minibatches of one epoch, gives 2 or 4)."""
    model, _ = _one_update(n_epochs=2, batch_size=N_ENVS * N_STEPS // 4)
    assert model.last_update_gradient_steps == 8
    assert GR2PO("MlpPolicy", make_vec_env(ShapedBoxEnv, n_envs=2)).last_update_gradient_steps is None  # before any update


def test_the_update_leaves_torchs_random_stream_as_it_was():
    """train()'s check that the updated policy samples finite actions must not draw from torch's generator
    (it would shift gSDE's and dropout's noise, and every run's reproducibility, by one check per update)."""
    model, _ = _one_update(n_epochs=2, clip_range=0.2)
    state = th.get_rng_state()
    model.train()  # the update itself draws nothing from torch (minibatches are numpy's, Adam is deterministic)
    assert th.equal(state, th.get_rng_state())
