"""
Where the group lives: the reductions GR2PO needs across the N envs of its group.

On one process (the default, :class:`LocalGroup`) every env of the group is in this process's VecEnv and
each reduction is the identity. ``sb3_gr2po.distributed`` spreads one group over many processes: its
subclass turns each reduction into a ``torch.distributed`` all-reduce, so the advantages and the update
are those that one process holding the whole group would compute. The core calls only these methods.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import torch as th


class LocalGroup:
    """All the group's envs in this process: nothing to exchange."""

    #: processes the group is spread over
    world_size = 1
    #: this process's index among them
    rank = 0

    def sum(self, array: np.ndarray) -> np.ndarray:
        """
        :param array: this process's partial sums (float64)
        :return: the element-wise sum over all processes
        """
        return array

    def max(self, array: np.ndarray) -> np.ndarray:
        """
        :param array: this process's values
        :return: the element-wise maximum over all processes
        """
        return array

    def mean(self, value: th.Tensor, what: str = "the KL divergence") -> th.Tensor:
        """
        :param value: a scalar tensor computed on this process's share of a minibatch
        :param what: what it is, for the error of a group that lost a process
        :return: its mean over all processes (every process gets the same value)
        """
        return value

    def average_gradients(self, parameters: Iterable[th.nn.Parameter]) -> None:
        """Replace each gradient by its mean over all processes (in place)."""


#: the group of a single process
LOCAL_GROUP = LocalGroup()
