"""
One rank of the distributed equivalence test (run as a script by tests/test_distributed.py), and the same
computation on one process holding the whole group (imported by the test).

A synthetic rollout of a group of 8 envs (fixed by a seed) is written into the buffers directly, so both
sides see exactly the same transitions; rank r holds envs 4r..4r+3. Minibatch orders are fixed so that
the single process's minibatch k is the union of the ranks' minibatches k.
"""

from __future__ import annotations

import os
import sys

import gymnasium as gym
import numpy as np
from stable_baselines3.common.logger import configure
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_gr2po.common.normalization import NormalizingFlattenExtractor

GROUP, STEPS, BATCH, EPOCHS = 8, 16, 32, 2
#: (name, target_kl, learning rate, further GR2PO arguments)
CASES = [
    ("plain", None, 3e-4, {}),
    ("kl_stop", 0.002, 3e-2, {}),
    ("by_episode_step", None, 3e-4, {"group_by": "episode_step"}),
    ("gae_index", None, 3e-4, {"advantage_estimator": "gae_group_index"}),
    ("obs_normalizer", None, 3e-4, {"policy_kwargs": {"features_extractor_class": NormalizingFlattenExtractor}}),
]


def synthetic_rollout(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    episode_starts = (rng.random((STEPS, GROUP)) < 0.15).astype(np.float32)
    episode_starts[0] = 1.0
    return {
        "observations": rng.normal(size=(STEPS, GROUP, 3)).astype(np.float32),
        "actions": rng.normal(size=(STEPS, GROUP, 1)).astype(np.float32),
        "rewards": (rng.normal(size=(STEPS, GROUP)) * 3 + np.arange(GROUP) * 0.5).astype(np.float32),
        "episode_starts": episode_starts,
    }


def local_orders(rank: int, world: int) -> list[np.ndarray]:
    """Each rank's minibatch order per epoch (the permutation of its own ``STEPS * GROUP / world`` rows)."""
    size = STEPS * GROUP // world
    return [np.random.default_rng(100 * epoch + rank).permutation(size) for epoch in range(EPOCHS)]


def union_orders(world: int) -> list[np.ndarray]:
    """The single-process orders whose minibatch k is the union of every rank's minibatch k."""
    local_envs, share = GROUP // world, BATCH // world
    orders = []
    for epoch in range(EPOCHS):
        per_rank = [local_orders(rank, world)[epoch] for rank in range(world)]
        order = []
        for k in range(STEPS * local_envs // share):
            for rank, permutation in enumerate(per_rank):
                local = permutation[k * share : (k + 1) * share]
                t, i = np.divmod(local, local_envs)
                order.extend(t * GROUP + rank * local_envs + i)
        orders.append(np.asarray(order))
    return orders


def run(rank: int, world: int, target_kl: float | None, learning_rate: float, group=None, **options) -> dict[str, np.ndarray]:
    """Fill the buffer with this process's share, compute the advantages, run one update."""
    from sb3_gr2po import GR2PO

    local_envs = GROUP // world
    env = DummyVecEnv([lambda: gym.make("Pendulum-v1")] * local_envs)
    kwargs = dict(
        n_steps=STEPS, batch_size=BATCH, n_epochs=EPOCHS, seed=0, target_kl=target_kl, learning_rate=learning_rate, **options
    )
    if group is None:
        model = GR2PO("MlpPolicy", env, **kwargs)
    else:
        from sb3_gr2po.distributed import DistributedGR2PO

        model = DistributedGR2PO("MlpPolicy", env, group=group, **kwargs)
    model.set_logger(configure(None, [""]))
    data = synthetic_rollout()
    envs = slice(rank * local_envs, (rank + 1) * local_envs)
    buffer = model.rollout_buffer
    buffer.reset()
    for t in range(STEPS):
        buffer.add(
            data["observations"][t, envs], data["actions"][t, envs], data["rewards"][t, envs], data["episode_starts"][t, envs]
        )
    buffer.set_log_probs(model._rollout_log_probs(buffer))
    buffer.compute_returns_and_advantage()
    orders = local_orders(rank, world) if group is not None else union_orders(2)
    buffer.minibatch_order = lambda size: orders.pop(0)  # type: ignore[method-assign]
    initial = np.concatenate([p.detach().cpu().numpy().ravel() for p in model.policy.parameters()])
    model.train()
    weights = np.concatenate([p.detach().cpu().numpy().ravel() for p in model.policy.parameters()])
    results = {
        "advantages": buffer.advantages.copy(),
        "initial": initial,
        "weights": weights,
        "n_updates": np.array(model._n_updates),
    }
    extractor = model.policy.features_extractor
    if isinstance(extractor, NormalizingFlattenExtractor):  # its statistics after the update: mean, var, count
        stats = extractor.normalizer
        results["obs_stats"] = np.concatenate([stats.running_mean.numpy(), stats.running_var.numpy(), [float(stats.count)]])
    return results


def one_rank_finds_its_policy_broken(rank: int, world: int, group) -> dict[str, np.ndarray]:
    """Rank 1's updated policy samples NaN actions (its own rows only): every rank must undo the update."""
    import torch as th

    from sb3_gr2po.distributed import DistributedGR2PO

    env = DummyVecEnv([lambda: gym.make("Pendulum-v1")] * (GROUP // world))
    model = DistributedGR2PO("MlpPolicy", env, group=group, n_steps=STEPS, batch_size=BATCH, n_epochs=EPOCHS, seed=0)
    model.set_logger(configure(None, [""]))
    model.learn(STEPS * GROUP)  # a first update, so the optimizer has state to restore
    if rank == 1:
        real = model.policy.get_distribution

        def broken(obs):  # training's log-probabilities are untouched, only the check's samples are NaN
            distribution = real(obs)
            distribution.get_actions = lambda deterministic=False: th.full((1,), float("nan"))
            return distribution

        model.policy.get_distribution = broken
    before = np.concatenate([p.detach().cpu().numpy().ravel() for p in model.policy.parameters()])
    try:
        model.learn(STEPS * GROUP, reset_num_timesteps=False)
        message = ""
    except ValueError as error:
        message = str(error)
    after = np.concatenate([p.detach().cpu().numpy().ravel() for p in model.policy.parameters()])
    undone = "a policy with non-finite actions or log-probabilities after the update" in message
    return {"undone": np.array(undone), "restored": np.array(bool(np.array_equal(before, after)))}


def merged_running_stats(rank: int, world: int, group) -> np.ndarray:
    """This rank's RunningMeanStd after its own updates, merged over ranks: mean, var, count."""
    from sb3_gr2po.distributed.group import snapshot

    stats = RunningMeanStd(shape=(3,))
    stats.update(np.full((5, 3), 0.5))  # the common history (as after the last merge)
    common = snapshot(stats)
    rng = np.random.default_rng(7)
    batches = [rng.normal(loc=rank_mean, size=(40 + 10 * r, 3)) for r, rank_mean in enumerate((1.0, -2.0))]
    for batch in np.array_split(batches[rank], 3):  # updated step by step, as VecNormalize does
        stats.update(batch)
    group.merge_running_stats(stats, common)
    return np.concatenate([stats.mean, stats.var, [stats.count]])


def main() -> None:
    out = sys.argv[1]
    from sb3_gr2po.distributed import init_group

    group = init_group("gloo", timeout_s=60)
    rank = group.rank
    results = {}
    for name, target_kl, lr, options in CASES:
        for key, value in run(rank, group.world_size, target_kl, lr, group, **options).items():
            results[f"{name}_{key}"] = value
    results["running_stats"] = merged_running_stats(rank, group.world_size, group)
    for key, value in one_rank_finds_its_policy_broken(rank, group.world_size, group).items():
        results[f"broken_{key}"] = value
    np.savez(os.path.join(out, f"rank{rank}.npz"), **results)


if __name__ == "__main__":
    main()
