"""
Throughput and communication of one GR2PO group on world size 1 and 2 (torchrun, gloo, loopback).

The group is the same in both (``--group`` envs: all on one rank, or half on each of two), as are
T, the minibatch and the epochs; rounds alternate 1 → 2 so that machine noise hits both alike. Each
run's ``summary.json`` (written by ``python -m sb3_gr2po.distributed``) gives transitions/s, seconds per
rollout and per update, and the bytes all-reduced per update, which are checked against
:func:`sb3_gr2po.distributed.group.bytes_per_update`.

    python -m sb3_gr2po.benchmark.distributed_scaling --rounds 3 --out benchmarks/results/distributed_scaling.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

from sb3_gr2po.distributed.group import bytes_per_update

OBSERVATION_SIZE = {"Hopper-v5": 11, "Walker2d-v5": 17, "HalfCheetah-v5": 17, "Ant-v5": 105, "Pendulum-v1": 3}


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def run_once(world: int, args: argparse.Namespace, out: Path) -> dict:
    command = [
        sys.executable, "-m", "torch.distributed.run", "--nproc-per-node", str(world), "--master-port", str(_free_port()),
        "-m", "sb3_gr2po.distributed", "--env", args.env, "--n-envs", str(args.group // world), "--normalize",
        "-n", str(args.rollouts * args.n_steps * args.group), "--out", str(out), "--hyperparams",
        f"n_steps={args.n_steps}", f"batch_size={args.batch_size}", f"n_epochs={args.n_epochs}",
        "policy_kwargs=dict(net_arch=[64, 64])", "target_kl=None",  # every minibatch steps, as bytes_per_update counts
    ]  # fmt: skip
    if args.envpool:
        command.append("--envpool")
    result = subprocess.run(command, capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    if result.returncode != 0:
        raise RuntimeError(f"{command} failed:\n{result.stderr[-3000:]}")
    return json.loads((out / "summary.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--envpool", action="store_true")
    parser.add_argument("--group", type=int, default=16, help="envs of the whole group (split over the ranks)")
    parser.add_argument("--n-steps", type=int, default=256)
    parser.add_argument("--batch-size", type=int, default=1024)
    parser.add_argument("--n-epochs", type=int, default=5)
    parser.add_argument("--rollouts", type=int, default=5, help="rollouts per run (the first is not timed)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", default="benchmarks/results/distributed_scaling.json")
    args = parser.parse_args()

    runs: dict[int, list[dict]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as folder:
        for round_index in range(args.rounds):
            for world in (1, 2):
                summary = run_once(world, args, Path(folder) / f"w{world}_r{round_index}")
                runs[world].append(summary)
                fps, update, sent = summary["fps"], summary["update_seconds_mean"], summary["bytes_reduced_per_update"]
                print(f"round {round_index} world {world}: {fps:.0f} transitions/s, update {update:.3f} s, {sent} B")
    timed = ("fps", "rollout_seconds_mean", "update_seconds_mean")
    medians = {world: {key: statistics.median(run[key] for run in found) for key in timed} for world, found in runs.items()}
    first = runs[2][0]
    minibatch_steps = first["n_epochs"] * first["n_steps"] * first["group_size"] // first["batch_size"]
    computed = bytes_per_update(first["n_steps"], minibatch_steps, first["parameters"], OBSERVATION_SIZE.get(args.env, 0))
    record = {
        "command": " ".join(sys.argv),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}, torch {torch.__version__}",
        "settings": vars(args),
        "runs": {str(world): results for world, results in runs.items()},
        "medians": {str(world): values for world, values in medians.items()},
        "fps_ratio_2_over_1": medians[2]["fps"] / medians[1]["fps"],
        "update_seconds_ratio_2_over_1": medians[2]["update_seconds_mean"] / medians[1]["update_seconds_mean"],
        "bytes_per_update_computed": computed,
        "bytes_per_update_measured": {str(world): results[0]["bytes_reduced_per_update"] for world, results in runs.items()},
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps({k: record[k] for k in ("medians", "fps_ratio_2_over_1", "bytes_per_update_computed")}, indent=1))


if __name__ == "__main__":
    main()
