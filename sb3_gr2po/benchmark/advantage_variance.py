"""
How much of GR2PO's advantage is the *state* rather than the *action* (issue 9's diagnosis).

GR2PO's advantage (eqs. 3-5) compares an env's return with the other envs' at the same rollout
index. Those envs are at other states (their episodes are out of phase), so part of ``G - μ_t`` is
the difference of the states' values, which no action at ``t`` caused: noise for the policy
gradient, which a critic (PPO's) removes and GR2PO's per-index mean cannot. This measures it:

1. train ``gr2po/default`` of the benchmark (EnvPool, N = 16, VecNormalize) for ``--train`` transitions;
2. collect ``--rollouts`` more rollouts with that policy (no update, normalisation frozen);
3. fit a regressor (an MLP, i.e. a critic fitted after the fact) from the observation and the
   rollout index to the z-scored return of eq. (5), on half of the envs (a quarter more for early
   stopping), and score it on the last quarter: its R² is the share of the advantage's variance that
   the state alone predicts. The same fit with the action as an input too gives the share that state
   and action predict: the difference is the part of the advantage that the action at ``t`` explains.

It also reports how much of the return's variance the per-index group mean of eq. (4) removes.

    python -m sb3_gr2po.benchmark.advantage_variance --envs Hopper-v5,Walker2d-v5,HalfCheetah-v5,Ant-v5 \\
        --train 300000 --seed 1000 --out benchmarks/results/advantage_variance.json
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.vec_env import VecNormalize

from sb3_gr2po.benchmark.configs import resolve_config
from sb3_gr2po.benchmark.training import build_model, git_sha, machine, make_train_env, versions
from sb3_gr2po.common.advantages import group_zscore
from sb3_gr2po.gr2po import GR2PO


def held_out_r2(inputs: np.ndarray, targets: np.ndarray, groups: np.ndarray, seed: int, steps: int = 4000) -> float:
    """
    R² on held-out rows of a 2 x 256 tanh MLP fitted with Adam on the MSE.

    Rows of group 0 are fitted, group 1 picks the fit's best step (early stopping, every 100 steps),
    group 2 is scored; each group is whole envs, so temporally correlated neighbours never straddle.

    :param inputs: ``(n, d)`` features
    :param targets: ``(n,)`` values to predict
    :param groups: ``(n,)`` 0 (fit), 1 (validation) or 2 (test)
    :param seed: torch seed of the fit
    :param steps: Adam steps at most (minibatches of 512)
    :return: ``1 - MSE / Var`` on the test rows (0: no better than their mean)
    """
    th.manual_seed(seed)
    x = th.as_tensor(inputs, dtype=th.float32)
    y = th.as_tensor(targets, dtype=th.float32)
    fit, validation, test = (th.as_tensor(groups == group) for group in (0, 1, 2))
    net = th.nn.Sequential(
        th.nn.Linear(x.shape[1], 256), th.nn.Tanh(), th.nn.Linear(256, 256), th.nn.Tanh(), th.nn.Linear(256, 1)
    )
    optimizer = th.optim.Adam(net.parameters(), lr=1e-3)
    fit_x, fit_y = x[fit], y[fit]
    generator = th.Generator().manual_seed(seed)

    def mse(rows: th.Tensor) -> float:
        with th.no_grad():
            return th.mean((net(x[rows]).squeeze(-1) - y[rows]) ** 2).item()

    best, best_state = mse(validation), copy.deepcopy(net.state_dict())
    for step in range(1, steps + 1):
        rows = th.randint(0, fit_x.shape[0], (512,), generator=generator)
        loss = th.mean((net(fit_x[rows]).squeeze(-1) - fit_y[rows]) ** 2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if step % 100 == 0 and (error := mse(validation)) < best:
            best, best_state = error, copy.deepcopy(net.state_dict())
    net.load_state_dict(best_state)
    return 1.0 - mse(test) / float(y[test].var(unbiased=False))


def measure(env_id: str, train: int, rollouts: int, seed: int) -> dict[str, Any]:
    """One task: train, collect, fit; the numbers of the module docstring."""
    resolved = resolve_config("gr2po", "default", env_id)
    env = VecNormalize(make_train_env(resolved, env_id, seed, threads=1), **resolved["normalize"])
    model = build_model(resolved, env, seed)
    assert isinstance(model, GR2PO)
    start = time.monotonic()
    model.learn(train)
    env.training = False  # the policy and its normalisation as trained
    callback = CallbackList([])
    callback.init_callback(model)
    buffer = model.rollout_buffer
    observations, actions, zscores, removed = [], [], [], []
    for _ in range(rollouts):
        model.collect_rollouts(env, callback, buffer, model.n_steps)
        returns = buffer.returns.astype(np.float64)
        zscore, _ = group_zscore(returns, model.normalize_eps)  # eq. (5), before the truncation of eq. (7)
        index = np.broadcast_to(np.arange(buffer.buffer_size)[:, None] / buffer.buffer_size, returns.shape)
        observations.append(np.concatenate([buffer.observations, index[..., None]], axis=-1))
        actions.append(buffer.actions.copy())
        zscores.append(zscore)
        within = np.square(returns - returns.mean(axis=1, keepdims=True)).sum()
        removed.append(1.0 - within / np.square(returns - returns.mean()).sum())
    n_envs = buffer.n_envs
    state = np.concatenate(observations).reshape(-1, observations[0].shape[-1])
    action = np.concatenate(actions).reshape(-1, actions[0].shape[-1])
    target = np.concatenate(zscores).reshape(-1)
    env_index = np.tile(np.arange(n_envs), len(target) // n_envs)
    groups = np.select([env_index < n_envs // 2, env_index < 3 * n_envs // 4], [0, 1], 2)  # 8 fit, 4 validate, 4 test
    r2_state = held_out_r2(state, target, groups, seed)
    r2_state_action = held_out_r2(np.concatenate([state, action], axis=1), target, groups, seed)
    return {
        "train_transitions": train,
        "measured_transitions": rollouts * buffer.buffer_size * n_envs,
        "action_std": float(th.exp(model.policy.log_std.detach()).mean()),
        "return_variance_removed_by_index_mean": float(np.mean(removed)),
        "advantage_r2_state": r2_state,
        "advantage_r2_state_and_action": r2_state_action,
        "seconds": time.monotonic() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", default="Hopper-v5,Walker2d-v5,HalfCheetah-v5,Ant-v5")
    parser.add_argument("--train", type=int, default=300_000, help="transitions of training before the measurement")
    parser.add_argument("--rollouts", type=int, default=16, help="rollouts measured (T x N transitions each)")
    parser.add_argument("--seed", type=int, default=1000, help="a tuning seed, not a reported one")
    parser.add_argument("--out", default="benchmarks/results/advantage_variance.json")
    args = parser.parse_args()
    th.set_num_threads(1)
    record: dict[str, Any] = {
        "command": "python -m sb3_gr2po.benchmark.advantage_variance "
        f"--envs {args.envs} --train {args.train} --rollouts {args.rollouts} --seed {args.seed} --out {args.out}",
        "config": "gr2po/default (sb3_gr2po/benchmark/suites.yml)",
        "git_sha": git_sha(),
        "versions": versions(),
        "machine": machine(1),
        "tasks": {},
    }
    for env_id in args.envs.split(","):
        record["tasks"][env_id] = measure(env_id, args.train, args.rollouts, args.seed)
        print(env_id, json.dumps(record["tasks"][env_id]), flush=True)
    with open(args.out, "w") as file:
        json.dump(record, file, indent=2)
        file.write("\n")


if __name__ == "__main__":
    main()
