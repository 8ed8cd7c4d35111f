"""
Transitions per second of ``python -m sb3_gr2po`` (the README's command, CartPole-v1, 50k
transitions) with one torch thread against PyTorch's default (one per core), alternating round by
round in one run so that machine noise and any other job hit both alike.

    python -m sb3_gr2po.benchmark.torch_threads --rounds 3 --out benchmarks/results/torch_threads.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile


def transitions_per_second(threads: int, timesteps: int) -> float:
    with tempfile.TemporaryDirectory() as folder:
        command = [sys.executable, "-m", "sb3_gr2po", "--timesteps", str(timesteps), "--threads", str(threads)]
        command += ["--save", os.path.join(folder, "model.zip")]
        output = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    return float(re.search(r"\(([\d,]+)/s\)", output).group(1).replace(",", ""))  # type: ignore[union-attr]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--timesteps", type=int, default=50_000)
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    settings = {"1 thread (--threads 1, the default)": 1, f"PyTorch's default ({os.cpu_count()} threads, --threads 0)": 0}
    rounds: dict[str, list[float]] = {name: [] for name in settings}
    for _ in range(args.rounds):
        for name, threads in settings.items():
            rounds[name].append(transitions_per_second(threads, args.timesteps))
    medians = {name: statistics.median(values) for name, values in rounds.items()}
    for name, values in rounds.items():
        print(f"{name}: median {medians[name]:,.0f} transitions/s, rounds {[round(v) for v in values]}")
    result = {
        "command": f"python -m sb3_gr2po --timesteps {args.timesteps} --threads {{1, 0}}",
        "rounds": rounds,
        "medians": medians,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "note": args.note,
    }
    if args.out:
        with open(args.out, "w") as file:
            json.dump(result, file, indent=2)


if __name__ == "__main__":
    main()
