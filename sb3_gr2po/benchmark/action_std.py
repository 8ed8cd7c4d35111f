"""
How much a trained policy still explores: the action std of benchmark runs' saved models (issue 9's
diagnosis). A Gaussian policy's state-independent ``log_std`` is its exploration noise; GR2PO's
per-index z-score gives the advantages unit variance whatever their signal, so without an entropy
bonus nothing holds that noise up, and a run whose return has stopped improving may be one whose noise
has collapsed.

For each run folder of the runner's work directory (``<work-dir>/<suite>/<run id>``) this loads the
model that folder holds, the last checkpoint of a run in flight (its ``state.json`` names it) or the
finished run's ``final.zip``, and records the std per action dimension, with the model's transition count.
Results are merged into ``--out`` by run id, so the file can gather runs measured at different times.

    python -m sb3_gr2po.benchmark.action_std \\
        benchmarks/in-flight/paper-walker2d/Walker2d-v5__gr2po__paper__seed42__80000000 \\
        --out benchmarks/results/action_std.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from sb3_gr2po.benchmark.configs import algorithm_class, load_suites
from sb3_gr2po.benchmark.results import write_atomic
from sb3_gr2po.benchmark.training import action_std, git_sha, machine, saved_model, versions


def measure(run_dir: Path) -> dict[str, Any]:
    """
    :param run_dir: a run's folder, ``<work-dir>/<suite>/<run id>`` as the runner names it
    :return: the saved model's transition count and its action std, per dimension and averaged
    :raises ValueError: when the folder is not one of a suite's runs, or the policy has no
        state-independent std (SAC's is state-dependent)
    """
    suite = load_suites().get(run_dir.parent.name)
    run = None if suite is None else suite.run_of(run_dir.name)
    if run is None:
        raise ValueError(f"{run_dir} is not a run folder of a suite (<work-dir>/<suite>/<run id>)")
    path = saved_model(run_dir)
    model = algorithm_class(run.algo).load(path, device="cpu")
    std = action_std(model)
    if std is None:
        raise ValueError(f"{run_dir.name}: the policy has no state-independent action std")
    return {
        "model": str(path.relative_to(run_dir.parent)),  # the run folder and the file in it
        "timesteps": int(model.num_timesteps),
        "action_std": [round(value, 5) for value in std],
        "action_std_mean": round(sum(std) / len(std), 5),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", nargs="+", type=Path, help="run folders of the runner's work directory")
    parser.add_argument("--out", type=Path, required=True, help="JSON file the results are merged into, by run id")
    args = parser.parse_args(argv)
    merged: dict[str, Any] = json.loads(args.out.read_text()) if args.out.exists() else {}
    merged.setdefault("runs", {})
    for run_dir in args.run_dirs:
        result = measure(run_dir)
        result.update(git_sha=git_sha(), versions=versions(), machine=machine(1))
        merged["runs"][run_dir.name] = result
        print(f"{run_dir.name}: {result['timesteps']:,} transitions, action std {result['action_std_mean']:.3f}", flush=True)
    merged["command"] = "python -m sb3_gr2po.benchmark.action_std RUN_DIR... --out " + str(args.out)
    write_atomic(args.out, (json.dumps(merged, indent=1, sort_keys=True) + "\n").encode())


if __name__ == "__main__":
    main(sys.argv[1:])
