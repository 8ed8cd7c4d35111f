"""
GR2PO on many processes and hosts: one group spread over the ranks of a ``torch.distributed`` job.

    torchrun --nproc-per-node 2 -m sb3_gr2po.distributed --env Hopper-v5 --n-envs 32 -n 1000000 --out runs/hopper

See ``docs/distributed.md``. The core (``sb3_gr2po.gr2po``, ``sb3_gr2po.common``) knows nothing of this
package: it calls the methods of :class:`sb3_gr2po.common.group.LocalGroup`, which
:class:`TorchDistributedGroup` implements with all-reduces.
"""

from __future__ import annotations

import datetime
import os

import torch as th
import torch.distributed as dist

from sb3_gr2po.distributed.algorithm import DistributedGR2PO
from sb3_gr2po.distributed.group import GroupLostError, TorchDistributedGroup

#: seconds a collective waits for the other ranks before failing (a dead rank must not hang the rest)
DEFAULT_TIMEOUT_S = 300.0


def init_group(backend: str | None = None, timeout_s: float = DEFAULT_TIMEOUT_S) -> TorchDistributedGroup:
    """
    Initialise the default process group from torchrun's environment (``RANK``, ``WORLD_SIZE``,
    ``MASTER_ADDR``, ``MASTER_PORT``; ``LOCAL_RANK`` picks the GPU) and return the GR2PO group over it.

    :param backend: ``gloo`` (CPU) or ``nccl`` (GPU); by default NCCL when CUDA is available, else gloo
    :param timeout_s: collective timeout: a rank that dies makes the others fail after at most this long
    :return: the group of all ranks
    """
    if timeout_s <= 0:
        raise ValueError(f"timeout_s must be > 0 seconds, got {timeout_s}")
    missing = [name for name in ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT") if name not in os.environ]
    if missing and not dist.is_initialized():
        raise RuntimeError(
            f"{missing} not set: launch with torchrun (torchrun --nproc-per-node K -m sb3_gr2po.distributed ...)"
        )
    if dist.is_initialized():
        backend = str(dist.get_backend())
    backend = backend or ("nccl" if th.cuda.is_available() else "gloo")
    device = "cpu"
    if backend == "nccl":
        local_rank = int(os.environ.get("LOCAL_RANK", 0))
        th.cuda.set_device(local_rank)
        device = f"cuda:{local_rank}"
    if not dist.is_initialized():
        dist.init_process_group(backend=backend, timeout=datetime.timedelta(seconds=timeout_s))
    return TorchDistributedGroup(device=device, timeout_s=timeout_s)


__all__ = ["DEFAULT_TIMEOUT_S", "DistributedGR2PO", "GroupLostError", "TorchDistributedGroup", "init_group"]
