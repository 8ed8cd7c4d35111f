"""
Why GR2PO limits BLAS to one thread during rollouts: rollout time of GR2PO on EnvPool Hopper-v5
(N = 512, T = 64) with the numpy rollout actor's BLAS at 1 thread (the default) vs unlimited
(OpenBLAS's default, one thread per core), alternating, in one process.

    python -m sb3_gr2po.benchmark.blas_threads --out benchmarks/results/blas_threads.json
"""

import argparse
import contextlib
import json
import statistics
import time
import warnings

import torch as th

from sb3_gr2po import GR2PO
from sb3_gr2po.common.envpool_vec_env import make_envpool_vec_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n-envs", type=int, default=512)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", default="benchmarks/results/blas_threads.json")
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    th.set_num_threads(1)
    n = args.n_envs
    # raw observations, as the committed measurement ran (before normalize_observations)
    model = GR2PO("MlpPolicy", make_envpool_vec_env("Hopper-v5", n, seed=0), n_steps=64, batch_size=64 * n // 4,
                  n_epochs=5, policy_kwargs=dict(net_arch=[64, 64]), normalize_observations=False,
                  device="cpu", seed=0)  # fmt: skip
    model.learn(64 * n)  # warm-up
    limited_sampler = model._action_sampler

    def unlimited_sampler():  # the same numpy actor, BLAS left at its default thread count
        sample, limits = limited_sampler()
        limits.restore_original_limits()  # threadpool_limits applies its limit when constructed
        return sample, contextlib.nullcontext()

    rollout_seconds: dict[str, list[float]] = {"blas_1_thread": [], "blas_default_threads": []}
    for _ in range(args.rounds):
        for label, sampler in (("blas_1_thread", limited_sampler), ("blas_default_threads", unlimited_sampler)):
            model._action_sampler = sampler  # type: ignore[method-assign]
            start = time.perf_counter()
            assert model.env is not None
            model.collect_rollouts(model.env, model._init_callback(None), model.rollout_buffer, model.n_steps)
            rollout_seconds[label].append(time.perf_counter() - start)
    medians = {k: statistics.median(v) for k, v in rollout_seconds.items()}
    slowdown = medians["blas_default_threads"] / medians["blas_1_thread"]
    print(f"N={n}: rollout {medians['blas_1_thread']:.2f} s with 1 BLAS thread, "
          f"{medians['blas_default_threads']:.2f} s with the default: {slowdown:.2f}x")  # fmt: skip
    with open(args.out, "w") as handle:
        json.dump({"command_args": vars(args), "rollout_seconds": rollout_seconds, "median": medians,
                   "default_over_limited": slowdown}, handle, indent=2)  # fmt: skip


if __name__ == "__main__":
    main()
