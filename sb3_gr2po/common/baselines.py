"""
A fitted state baseline for the Monte-Carlo return: **not the paper's method** (GR2PO's
``state_baseline=True`` option).

The paper's only baseline is the per-index group mean ``μ_t`` of eq. (4): the best predictor of the
return from the rollout index alone. When the group's episodes are out of phase, most of ``G_t - μ_t``
is the difference between the envs' *states* (``python -m sb3_gr2po.benchmark.advantage_variance``: on
Hopper-v5 the state predicts 84 % of the z-scored return on held-out envs), which no action at ``t``
caused. This regressor predicts ``G_t`` from the observation and the rollout index (the zero tail of
eq. 3 makes the return depend on how far the rollout's end is), so that the group statistics of
eqs. (4)-(5) are taken of what the state does not explain.

It is a critic trained on Monte-Carlo returns (no bootstrap, no TD): with it GR2PO is no longer
critic-free. To keep the baseline independent of the actions it scores, a rollout is scored with the
regressor as fitted on the *earlier* rollouts, and only then fitted on this one.
"""

from __future__ import annotations

import numpy as np
import torch as th
from torch import nn


class StateBaseline(nn.Module):
    """
    ``V(s, t/T) ≈ G_t``: an MLP on the flat observation and the rollout index, fitted by MSE on
    standardised returns (a running mean and variance of all returns seen, kept in the state dict).

    :param observation_dim: size of the flat observation
    :param net_arch: hidden layer sizes
    :param learning_rate: Adam's learning rate
    """

    return_mean: th.Tensor
    return_var: th.Tensor
    return_count: th.Tensor

    def __init__(self, observation_dim: int, net_arch: tuple[int, ...] = (64, 64), learning_rate: float = 1e-3):
        super().__init__()
        layers: list[nn.Module] = []
        size = observation_dim + 1  # + the rollout index t / T
        for hidden in net_arch:
            layers += [nn.Linear(size, hidden), nn.Tanh()]
            size = hidden
        layers.append(nn.Linear(size, 1))
        self.net = nn.Sequential(*layers)
        self.register_buffer("return_mean", th.zeros((), dtype=th.float64))
        self.register_buffer("return_var", th.ones((), dtype=th.float64))
        self.register_buffer("return_count", th.zeros((), dtype=th.float64))
        self.optimizer = th.optim.Adam(self.net.parameters(), lr=learning_rate)

    @staticmethod
    def features(observations: np.ndarray) -> th.Tensor:
        """
        :param observations: ``(T, N, *obs_shape)`` observations of a rollout
        :return: ``(T * N, obs_dim + 1)`` float32 inputs, row-major ``(t, i)``: the flat observation and ``t / T``
        """
        steps, n_envs = observations.shape[:2]
        flat = observations.reshape(steps, n_envs, -1).astype(np.float32, copy=False)
        index = np.broadcast_to((np.arange(steps, dtype=np.float32) / steps)[:, None, None], (steps, n_envs, 1))
        return th.as_tensor(np.concatenate([flat, index], axis=-1).reshape(steps * n_envs, -1))

    def predict(self, inputs: th.Tensor) -> np.ndarray:
        """
        :param inputs: :meth:`features` rows
        :return: ``(rows,)`` float64 predicted returns
        """
        with th.no_grad():
            standardised = self.net(inputs).squeeze(-1).double()
        return (standardised * th.sqrt(self.return_var) + self.return_mean).numpy()

    def _update_return_statistics(self, returns: np.ndarray) -> None:
        """Chan et al.'s parallel update of the running mean and variance (SB3's ``RunningMeanStd``)."""
        batch_mean, batch_var, batch_count = float(returns.mean()), float(returns.var()), float(returns.size)
        count = float(self.return_count)
        total = count + batch_count
        delta = batch_mean - float(self.return_mean)
        mean = float(self.return_mean) + delta * batch_count / total
        m2 = float(self.return_var) * count + batch_var * batch_count + delta**2 * count * batch_count / total
        self.return_mean.fill_(mean)
        self.return_var.fill_(max(m2 / total, 1e-8))
        self.return_count.fill_(total)

    def fit(self, inputs: th.Tensor, returns: np.ndarray, batch_size: int, n_epochs: int) -> float:
        """
        ``n_epochs`` passes of shuffled minibatches of the MSE on standardised returns.

        :param inputs: :meth:`features` rows
        :param returns: ``(rows,)`` Monte-Carlo returns (eq. 3)
        :param batch_size: minibatch size
        :param n_epochs: passes over the rows
        :return: the last epoch's mean squared error (standardised units)
        """
        self._update_return_statistics(returns)
        targets = th.as_tensor((returns - float(self.return_mean)) / np.sqrt(float(self.return_var)), dtype=th.float32)
        losses: list[float] = []
        for _ in range(n_epochs):
            losses = []
            for rows in th.randperm(len(targets)).split(batch_size):
                loss = th.mean((self.net(inputs[rows]).squeeze(-1) - targets[rows]) ** 2)
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                losses.append(loss.item())
        return float(np.mean(losses))
