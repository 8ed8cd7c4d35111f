"""
One GR2PO group spread over the processes of a ``torch.distributed`` process group.

Each process (rank) steps its own share of the group's envs. What GR2PO needs from the others is small:
per rollout index a count, a sum and a sum of squared deviations (eqs. 4-5) and the flat-group test; per
minibatch the gradient and, with ``target_kl``, the KL; per update the vote that the updated policy is finite;
per rollout the VecNormalize statistics. Every
exchange is one ``all_reduce`` (gloo on CPU, NCCL on GPU), which raises :class:`GroupLostError` when a
rank died or did not answer within the process group's timeout, rather than waiting for ever.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import torch as th
import torch.distributed as dist
from stable_baselines3.common.running_mean_std import RunningMeanStd

from sb3_gr2po.common.group import LocalGroup


class GroupLostError(RuntimeError):
    """A collective of the group failed: another rank died, or did not answer within the timeout."""


class TorchDistributedGroup(LocalGroup):
    """
    The group of all ranks of the default ``torch.distributed`` process group (already initialised,
    e.g. by :func:`sb3_gr2po.distributed.init_group` under ``torchrun``).

    :param device: where the exchanged tensors live: ``cpu`` for gloo, the rank's GPU for NCCL
    :param timeout_s: the process group's collective timeout, for the error message
    """

    def __init__(self, device: th.device | str = "cpu", timeout_s: float | None = None):
        if not dist.is_available() or not dist.is_initialized():
            raise RuntimeError(
                "TorchDistributedGroup needs an initialised torch.distributed process group: launch with "
                "torchrun (python -m sb3_gr2po.distributed) or call sb3_gr2po.distributed.init_group() first"
            )
        self.world_size = dist.get_world_size()
        self.rank = dist.get_rank()
        self.device = th.device(device)
        self.timeout_s = timeout_s
        #: bytes this rank sent into all-reduces since the counter was last reset (payload only)
        self.bytes_reduced = 0

    # -- the collectives -------------------------------------------------------------------------
    def _collective(self, run: Any, what: str) -> None:
        """Run one collective; a dead or silent peer becomes :class:`GroupLostError` naming this rank."""
        try:
            run()
        except Exception as error:  # gloo raises RuntimeError, newer torch DistBackendError / DistNetworkError
            waited = f" within the {self.timeout_s:g} s timeout" if self.timeout_s else ""
            cause = str(error).splitlines()[0] if str(error) else ""
            raise GroupLostError(
                f"rank {self.rank} of {self.world_size}: the {what} failed: another rank of the group "
                f"died or did not answer{waited} ({type(error).__name__}: {cause}). "
                "Every rank stops; resume from the last checkpoint rank 0 saved."
            ) from error

    def _all_reduce(self, tensor: th.Tensor, op: Any, what: str) -> th.Tensor:
        self.bytes_reduced += tensor.numel() * tensor.element_size()
        self._collective(lambda: dist.all_reduce(tensor, op=op), f"all-reduce of {what}")
        return tensor

    def sum(self, array: np.ndarray) -> np.ndarray:
        tensor = th.as_tensor(np.ascontiguousarray(array, dtype=np.float64), device=self.device).clone()
        return self._all_reduce(tensor, dist.ReduceOp.SUM, "the group statistics").cpu().numpy()

    def max(self, array: np.ndarray) -> np.ndarray:
        tensor = th.as_tensor(np.ascontiguousarray(array, dtype=np.float64), device=self.device).clone()
        return self._all_reduce(tensor, dist.ReduceOp.MAX, "the group extremes").cpu().numpy()

    def mean(self, value: th.Tensor, what: str = "the KL divergence") -> th.Tensor:
        tensor = value.detach().reshape(1).to(device=self.device, dtype=th.float64).clone()
        return self._all_reduce(tensor, dist.ReduceOp.SUM, what)[0] / self.world_size

    def average_gradients(self, parameters: Iterable[th.nn.Parameter]) -> None:
        """One all-reduce of every gradient, flattened, then divided by the world size (DDP's average)."""
        grads = [param.grad for param in parameters if param.grad is not None]
        if not grads:
            return
        flat = th.cat([grad.reshape(-1) for grad in grads])
        device = flat.device
        flat = self._all_reduce(flat.to(self.device), dist.ReduceOp.SUM, "the gradients").to(device)
        flat /= self.world_size
        offset = 0
        for grad in grads:
            grad.copy_(flat[offset : offset + grad.numel()].view_as(grad))
            offset += grad.numel()

    def _broadcast(self, tensor: th.Tensor, what: str) -> None:
        self._collective(lambda: dist.broadcast(tensor, src=0), f"broadcast of {what}")

    def broadcast_module(self, module: th.nn.Module) -> None:
        """Give every rank rank 0's parameters and buffers (all ranks start the same policy)."""
        for tensor in module.state_dict().values():
            staged = tensor.detach().to(self.device).clone()
            self._broadcast(staged, "the initial weights")
            tensor.copy_(staged.to(tensor.device))

    # -- VecNormalize ------------------------------------------------------------------------------
    def broadcast_running_stats(self, stats: RunningMeanStd) -> None:
        """Give every rank rank 0's running statistics (a common starting point for :meth:`merge_running_stats`)."""
        packed = th.as_tensor(np.concatenate([stats.mean.ravel(), stats.var.ravel(), [stats.count]]), device=self.device)
        packed = packed.to(th.float64).clone()
        self._broadcast(packed, "the VecNormalize statistics")
        values = packed.cpu().numpy()
        size = stats.mean.size
        stats.mean = values[:size].reshape(stats.mean.shape).copy()
        stats.var = values[size : 2 * size].reshape(stats.var.shape).copy()
        stats.count = float(values[-1])

    def merge_running_stats(self, stats: RunningMeanStd, previous: tuple[np.ndarray, np.ndarray, float]) -> None:
        """
        Merge what every rank added to ``stats`` since the common state ``previous`` = (mean, var, count).

        Count, sum and sum of squares add over ranks; each rank's additions are recovered from its
        running statistics and the common state, summed over ranks, and added to the common state.

        :param stats: this rank's running statistics (overwritten with the merged ones)
        :param previous: the statistics every rank had after the last merge
        """
        mean0, var0, count0 = previous
        count = stats.count
        added = np.concatenate(
            [
                [count - count0],
                (stats.mean * count - mean0 * count0).ravel(),
                ((stats.var + np.square(stats.mean)) * count - (var0 + np.square(mean0)) * count0).ravel(),
            ]
        )
        total = self.sum(added)
        size = stats.mean.size
        merged_count = count0 + total[0]
        merged_mean = (mean0 * count0 + total[1 : 1 + size].reshape(mean0.shape)) / merged_count
        second_moment = ((var0 + np.square(mean0)) * count0 + total[1 + size :].reshape(mean0.shape)) / merged_count
        stats.mean = merged_mean
        stats.var = np.maximum(second_moment - np.square(merged_mean), 0.0)
        stats.count = float(merged_count)


def running_stats_of(vec_normalize: Any) -> list[RunningMeanStd]:
    """The RunningMeanStd objects of a VecNormalize that it updates while training (observations, returns)."""
    found: list[RunningMeanStd] = []
    if vec_normalize.norm_obs:
        obs_rms = vec_normalize.obs_rms
        found.extend(obs_rms.values() if isinstance(obs_rms, dict) else [obs_rms])
    if vec_normalize.norm_reward:
        found.append(vec_normalize.ret_rms)
    return found


def snapshot(stats: RunningMeanStd) -> tuple[np.ndarray, np.ndarray, float]:
    """:return: a copy of ``(mean, var, count)``"""
    return (
        np.array(stats.mean, dtype=np.float64, copy=True),
        np.array(stats.var, dtype=np.float64, copy=True),
        float(stats.count),
    )


def bytes_per_update(
    n_steps: int,
    minibatch_steps: int,
    parameters: int,
    normalized_observation_size: int = 0,
    normalized_reward: bool = False,
    estimator_is_return: bool = True,
    target_kl: bool = False,
    policy_normalized_observation_size: int = 0,
) -> int:
    """
    The payload one rank puts into all-reduces for one rollout and its update, as
    :class:`TorchDistributedGroup` sends it (a ring all-reduce moves about twice this over each link).

    :param n_steps: rows of the rollout buffer: ``T``, plus ``return_lookahead`` when set
    :param minibatch_steps: optimizer steps of the update (``n_epochs`` x minibatches, unless the KL stopped it)
    :param parameters: number of policy parameters (float32 gradients)
    :param normalized_observation_size: observation size VecNormalize normalises (0: none)
    :param normalized_reward: whether VecNormalize normalises rewards
    :param estimator_is_return: ``"return"`` (the z-scored signal is the return: one set of statistics)
    :param target_kl: whether the KL is all-reduced at every minibatch
    :param policy_normalized_observation_size: observation size the actor's own normaliser normalises
        (``normalize_observations``; 0: none), whose statistics take the update's observations
    :return: bytes
    """
    statistics = 5 * n_steps * 8 * (1 if estimator_is_return else 2)  # counts, sums, squared deviations, extremes
    normalization = (1 + 2 * normalized_observation_size) * 8 if normalized_observation_size else 0
    normalization += 3 * 8 if normalized_reward else 0
    # the actor's normaliser: count and sums, then squared deviations from the new mean
    normalization += (1 + 2 * policy_normalized_observation_size) * 8 if policy_normalized_observation_size else 0
    per_minibatch = parameters * 4 + (8 if target_kl else 0)
    finite_policy_vote = 8  # GR2PO.train: whether any rank's updated policy is non-finite
    return statistics + normalization + minibatch_steps * per_minibatch + finite_policy_vote
