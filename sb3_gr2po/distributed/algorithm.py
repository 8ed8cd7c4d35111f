"""``DistributedGR2PO``: GR2PO whose group is spread over the ranks of a ``torch.distributed`` job."""

from __future__ import annotations

import time
import zlib
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

from sb3_gr2po.common.advantages import ESTIMATOR_NAMES, GROUPINGS
from sb3_gr2po.common.buffers import GroupReturnRolloutBuffer
from sb3_gr2po.distributed.group import TorchDistributedGroup, running_stats_of, snapshot
from sb3_gr2po.gr2po import GR2PO

_NO_STATE_BASELINE = (
    "state_baseline=True is not supported across processes yet (each rank would fit its own regressor): "
    "train it on one process, or leave state_baseline=False"
)


#: what the ranks must agree on before rank 0's weights are broadcast (each tensor, one by one)
NETWORK_SETTINGS = ("policy tensors", "policy parameters", "policy buffers", "policy layout")


def _layout_checksum(policy: th.nn.Module) -> int:
    """A 32-bit checksum of the network's modules (activations included) and of each tensor's name, shape and dtype."""
    tensors = [(name, tuple(tensor.shape), str(tensor.dtype)) for name, tensor in policy.state_dict().items()]
    return zlib.crc32(f"{policy}{tensors}".encode())  # exact in the float64 of the agreement check


class DistributedGR2PO(GR2PO):
    """
    GR2PO with one group spread over every rank of the default ``torch.distributed`` process group.

    Each rank passes its own share of the group as ``env`` (the same number of envs on every rank, of
    the same task); the algorithm is GR2PO's with the group being the union of all ranks' envs:

    - the per-index mean and sample std of eqs. (4)-(5), the flat-group rule and the GAE variant's
      mean return are computed over every rank's envs (all-reduced sums);
    - ``batch_size`` is the whole group's minibatch: each rank draws ``batch_size / world_size`` rows
      of its own rollout, and the gradients are averaged over ranks before clipping, so the update is
      the single-process update on the union minibatch; the KL early stop uses the ranks' mean KL;
    - ``num_timesteps`` and ``total_timesteps`` count the whole group's transitions;
    - VecNormalize statistics are merged over ranks at the end of every rollout;
    - all ranks start from rank 0's weights (broadcast at set-up).

    Only rank 0 should log, evaluate and save (``python -m sb3_gr2po.distributed`` does so); a file it
    saves is a plain GR2PO model, for ``GR2PO.load()`` on one machine or ``DistributedGR2PO.load()`` on
    any number of ranks.

    :param args: as :class:`~sb3_gr2po.GR2PO`; ``env`` is this rank's share of the group
    :param group: the distributed group; by default all ranks of the initialised process group
    :param kwargs: as :class:`~sb3_gr2po.GR2PO`
    """

    group: TorchDistributedGroup

    def __init__(self, *args: Any, group: TorchDistributedGroup | None = None, **kwargs: Any):
        if kwargs.get("state_baseline"):
            raise ValueError(_NO_STATE_BASELINE)
        self.group = group if group is not None else TorchDistributedGroup()
        #: (rollout seconds, update seconds, bytes all-reduced) of every rollout + update of the last learn()
        self.timings: list[tuple[float, float, int]] = []
        self._rollout_seconds = 0.0
        if self.group.rank != 0:
            kwargs["verbose"] = 0  # rank 0 speaks for the group
            kwargs["tensorboard_log"] = None
        super().__init__(*args, **kwargs)

    def _group_default_batch_size(self) -> int:
        """``batch_size=None``: each rank's share is GR2PO's default for its own rollout, so the group's minibatch
        is a multiple of the world size (at construction, and again in ``learn()`` after a ``load()``)."""
        return self.group.world_size * self.default_batch_size(self.n_steps * self.n_envs)

    def _excluded_save_params(self) -> list[str]:
        # a saved file is a plain GR2PO model: nothing of this process's share of the group goes in it
        return [*super()._excluded_save_params(), "timings", "_rollout_seconds", "_common_statistics"]

    def _setup_model(self) -> None:
        batch_size = self.batch_size
        # None (load(batch_size=None)) or the saved automatic value (a load() on another world size): learn() works it out
        chosen = batch_size is not None and batch_size != getattr(self, "_adaptive_batch_size", None)
        if chosen and batch_size % self.group.world_size != 0:
            raise ValueError(
                f"batch_size (the whole group's minibatch) must be a multiple of the world size {self.group.world_size} "
                f"so that every rank draws an equal share, got {batch_size}"
            )
        super()._setup_model()
        if self.group.rank != 0:  # also after load(), which restores rank 0's saved settings
            self.verbose = 0
            self.tensorboard_log = None
        # the broadcast sends each tensor of rank 0's policy: another network on a rank would hang or abort it
        self._check_ranks_agree(NETWORK_SETTINGS)
        self.group.broadcast_module(self.policy)

    def _check_ranks_agree(self, names: tuple[str, ...] | None = None) -> None:
        """
        :param names: the settings to compare (all of them by default, before training; the network's at set-up)
        :raises ValueError: on every rank, when the ranks would call different collectives (a hang) or
            average different things: every rank needs the same share of envs, rollout, minibatch,
            epochs, network and normalisation
        """
        vec_normalize = self._vec_normalize_env
        normalizing = vec_normalize is not None and vec_normalize.training
        values = {
            "n_envs": self.n_envs,
            "n_steps": self.n_steps,
            "return_lookahead": self.return_lookahead,
            "group_by": GROUPINGS.index(self.group_by),  # another grouping calls other collectives
            "advantage_estimator": ESTIMATOR_NAMES.index(self.advantage_estimator),
            "batch_size": self.batch_size,
            "n_epochs": self.n_epochs,
            "target_kl set": int(self.target_kl is not None),
            "policy tensors": len(self.policy.state_dict()),
            "policy parameters": sum(param.numel() for param in self.policy.parameters()),
            "policy buffers": sum(buffer.numel() for buffer in self.policy.buffers()),  # e.g. observation statistics
            "policy layout": _layout_checksum(self.policy),  # equal totals, other shapes or activations
            "VecNormalize training": int(normalizing),
            "normalised observation size": sum(s.mean.size for s in running_stats_of(vec_normalize)) if normalizing else 0,
        }
        if names is not None:
            values = {name: values[name] for name in names}
        local = np.array(list(values.values()), dtype=np.float64)
        highest, lowest = self.group.max(local), -self.group.max(-local)
        differ = [name for name, high, low in zip(values, highest, lowest, strict=True) if high != low]
        if differ:
            raise ValueError(
                f"the ranks of the group disagree on {differ} (this rank, {self.group.rank}: "
                f"{ {name: values[name] for name in differ} }): give every rank the same settings and the same number of envs"
            )

    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        if self.state_baseline:  # a loaded model
            raise ValueError(_NO_STATE_BASELINE)
        self._check_ranks_agree()
        self.timings = []
        self._common_statistics: list[tuple[np.ndarray, np.ndarray, float]] = []
        self._synchronize_normalization(start=True)
        return super()._setup_learn(*args, **kwargs)

    def _synchronize_normalization(self, start: bool = False) -> None:
        """Rank 0's VecNormalize statistics to every rank (``start``), or every rank's additions merged."""
        vec_normalize = self._vec_normalize_env
        if vec_normalize is None or not vec_normalize.training:
            return
        all_stats = running_stats_of(vec_normalize)
        for index, stats in enumerate(all_stats):
            if start:
                self.group.broadcast_running_stats(stats)
            else:
                self.group.merge_running_stats(stats, self._common_statistics[index])
        self._common_statistics = [snapshot(stats) for stats in all_stats]

    def collect_rollouts(self, env: VecEnv, callback: BaseCallback, rollout_buffer: Any, n_rollout_steps: int) -> bool:
        """GR2PO's rollout (with the group statistics over all ranks), then the VecNormalize statistics merged."""
        assert isinstance(rollout_buffer, GroupReturnRolloutBuffer)
        self.group.bytes_reduced = 0
        start = time.perf_counter()
        completed = super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        if completed:
            self._synchronize_normalization()
        self._rollout_seconds = time.perf_counter() - start
        return completed

    def train(self) -> None:
        start = time.perf_counter()
        super().train()
        update_seconds = time.perf_counter() - start
        self.timings.append((self._rollout_seconds, update_seconds, self.group.bytes_reduced))
        self.logger.record("distributed/world_size", self.group.world_size)
        self.logger.record("distributed/local_envs", self.n_envs)
        self.logger.record("distributed/rollout_seconds", self._rollout_seconds)
        self.logger.record("distributed/update_seconds", update_seconds)
        # payload this rank put into all-reduces over the rollout and its update (statistics, KL, gradients)
        self.logger.record("distributed/bytes_reduced_per_update", self.group.bytes_reduced)
