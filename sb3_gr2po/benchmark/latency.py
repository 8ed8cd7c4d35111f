"""
Batch-1 deployment latency of a GR2PO actor, following the paper's TX2 protocol.

Deterministic FP32 inference with batch size 1, timed end to end from a raw CPU observation
(float64, as an env returns it) to a CPU action, preprocessing and observation normalisation
included; 10 timing blocks of 2000 calls, reported as the mean and sample standard deviation of
the per-call latency over the blocks. Backends:

- ``predict``: ``model.predict(vec_normalize.normalize_obs(obs), deterministic=True)``, SB3's path;
- ``torch``: the exported module (normalisation folded in) called directly under ``inference_mode``;
- ``onnxruntime``: the ``.onnx`` file, one-thread CPU session (see ``ort_session``);
- ``ort identity``: an ONNX graph that only copies its input, run the same way: onnxruntime's own
  per-call floor, reported so that the gap to it is visible;
- ``torch cuda``: the module on the GPU, host->device->host copies and synchronisation included
  (only when CUDA is available).

The actors are randomly initialised ``ActorPolicy`` networks of the named sizes (latency does not
depend on the weights' values), with random VecNormalize statistics.

    python -m sb3_gr2po.benchmark.latency --out benchmarks/results/latency.md
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_gr2po.export.onnx_export import DeterministicActor, export_onnx, ort_session
from sb3_gr2po.gr2po.policies import ActorPolicy

# (observation dim, action dim) of the MuJoCo v5 tasks, default observation settings.
ENV_DIMS = {"Hopper": (11, 3), "Walker2d": (17, 6), "Ant": (105, 8), "Humanoid": (348, 17)}


class SpacesOnlyEnv(gym.Env):
    """An env that only carries spaces: enough to build VecNormalize statistics around."""

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space):
        self.observation_space, self.action_space = observation_space, action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        return self.observation_space.sample(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        return self.observation_space.sample(), 0.0, False, False, {}


def random_statistics(observation_space: spaces.Box, action_space: spaces.Space, rng: np.random.Generator) -> VecNormalize:
    """VecNormalize with random (but fixed-seed) observation mean and variance."""
    stats = VecNormalize(DummyVecEnv([lambda: SpacesOnlyEnv(observation_space, action_space)]), norm_reward=False)
    assert isinstance(stats.obs_rms, RunningMeanStd)
    stats.obs_rms.mean = rng.normal(size=observation_space.shape)
    stats.obs_rms.var = rng.uniform(0.1, 4.0, size=observation_space.shape)
    return stats


def time_blocks(call: Callable[[np.ndarray], object], observations: np.ndarray, blocks: int, calls: int) -> list[float]:
    """Per-call latency (seconds) of each block; ``observations`` are cycled through."""
    for i in range(min(500, calls)):  # warm-up
        call(observations[i % len(observations)])
    latencies = []
    for _ in range(blocks):
        start = time.perf_counter()
        for i in range(calls):
            call(observations[i % len(observations)])
        latencies.append((time.perf_counter() - start) / calls)
    return latencies


def identity_graph(path: Path, obs_dim: int) -> Path:
    import onnx
    from onnx import TensorProto, helper

    graph = helper.make_graph(
        [helper.make_node("Identity", ["observation"], ["action"])],
        "identity",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["batch", obs_dim])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["batch", obs_dim])],
    )
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), str(path))
    return path


def benchmark_actor(name: str, net_arch: list[int], blocks: int, calls: int, folder: Path) -> dict[str, object]:
    obs_dim, act_dim = ENV_DIMS[name]
    rng = np.random.default_rng(0)
    observation_space = spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (act_dim,), np.float32)
    policy = ActorPolicy(observation_space, action_space, lambda _: 3e-4, net_arch=net_arch).eval()
    stats = random_statistics(observation_space, action_space, rng)
    observations = rng.normal(scale=3.0, size=(2000, obs_dim))  # float64, as MuJoCo returns them
    onnx_path = export_onnx(policy, folder / f"{name}.onnx", vec_normalize=stats)
    session = ort_session(onnx_path)
    identity = ort_session(identity_graph(folder / f"identity_{obs_dim}.onnx", obs_dim))
    module = DeterministicActor(policy, stats).eval()
    outputs = ["action"]  # naming the output skips a per-call lookup in onnxruntime's Python wrapper

    def via_predict(obs: np.ndarray) -> np.ndarray:
        return policy.predict(stats.normalize_obs(obs), deterministic=True)[0]

    def via_torch(obs: np.ndarray) -> np.ndarray:
        with th.inference_mode():
            return module(th.from_numpy(obs.astype(np.float32)).unsqueeze(0)).numpy()[0]

    def via_onnxruntime(obs: np.ndarray) -> np.ndarray:
        return session.run(outputs, {"observation": obs.astype(np.float32).reshape(1, -1)})[0][0]

    def via_identity(obs: np.ndarray) -> np.ndarray:
        return identity.run(outputs, {"observation": obs.astype(np.float32).reshape(1, -1)})[0][0]

    backends: dict[str, Callable[[np.ndarray], object]] = {
        "predict": via_predict,
        "torch": via_torch,
        "onnxruntime": via_onnxruntime,
        "ort identity": via_identity,
    }
    if th.cuda.is_available():
        cuda_module = DeterministicActor(policy, stats).to("cuda").eval()

        def via_cuda(obs: np.ndarray) -> np.ndarray:
            with th.inference_mode():
                out = cuda_module(th.from_numpy(obs.astype(np.float32)).unsqueeze(0).to("cuda"))
                return out.cpu().numpy()[0]  # .cpu() synchronises

        backends["torch cuda"] = via_cuda

    np.testing.assert_allclose(via_onnxruntime(observations[0]), via_predict(observations[0]), atol=1e-5)
    n_params = sum(p.numel() for p in policy.parameters())
    state_bytes = 4 * (n_params + 2 * obs_dim)  # float32 weights + mean and 1/std
    latency = {label: time_blocks(call, observations, blocks, calls) for label, call in backends.items()}
    return {
        "env": name,
        "net_arch": "x".join(map(str, net_arch)),
        "params": n_params,
        "size_mib": state_bytes / 2**20,
        "onnx_file_kib": onnx_path.stat().st_size / 1024,
        "latency_us": {k: (statistics.mean(v) * 1e6, statistics.stdev(v) * 1e6) for k, v in latency.items()},
    }


def markdown(rows: list[dict[str, object]], blocks: int, calls: int) -> str:
    labels = list(rows[0]["latency_us"])  # type: ignore[call-overload]
    header = ["Environment", "Actor", "Actor params", "Size (MiB)", *[f"{k} (µs)" for k in labels], "predict / onnxruntime"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lat: dict[str, tuple[float, float]] = row["latency_us"]  # type: ignore[assignment]
        cells = [
            str(row["env"]),
            str(row["net_arch"]),
            f"{row['params']:,}",
            f"{row['size_mib']:.3f}",
            *[f"{m:.2f} ± {s:.2f}" for m, s in lat.values()],
            f"{lat['predict'][0] / lat['onnxruntime'][0]:.1f}×",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    import onnxruntime

    lines += [
        "",
        f"Deterministic FP32, batch 1, raw float64 observation -> action, VecNormalize folded in; "
        f"mean ± sample std of the per-call latency over {blocks} blocks of {calls} calls. "
        f"torch {th.__version__} ({th.get_num_threads()} thread), onnxruntime {onnxruntime.__version__} "
        f"(1 intra-op thread, sequential, ORT_ENABLE_ALL), Python {platform.python_version()}, "
        f"{platform.machine()} with {__import__('os').cpu_count()} cores.",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_gr2po.benchmark.latency", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--envs", default="Hopper,Walker2d,Ant,Humanoid", help=f"comma-separated, of {list(ENV_DIMS)}")
    parser.add_argument("--net-arch", default="64,64;256,256", help="actor hidden layers; ';' separates several")
    parser.add_argument("--blocks", type=int, default=10)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--out", help="also write the markdown table here")
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for arch in args.net_arch.split(";"):
            for name in args.envs.split(","):
                rows.append(benchmark_actor(name, [int(x) for x in arch.split(",")], args.blocks, args.calls, Path(folder)))
                print(f"  measured {name} {arch}", flush=True)
    table = markdown(rows, args.blocks, args.calls)
    print(table)
    if args.out:
        Path(args.out).write_text(table + "\n")


if __name__ == "__main__":
    main()
