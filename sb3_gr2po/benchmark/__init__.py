"""
The experiment tooling of sb3-gr2po, in one place. Nothing in the algorithm imports it.

Learning (the benchmark runner, ``python -m sb3_gr2po.benchmark list|run|report``):
``suites.yml`` (the grids) → ``configs`` (resolved, hashed settings) → ``runner`` (runs as trials of
an Optuna grid study) → ``training`` (one run: train, evaluate, checkpoint, curve) → ``results`` (the
CSV rows) → ``report`` (``docs/benchmark.md`` from the CSVs alone).

Speed and fidelity measurements, each ``python -m sb3_gr2po.benchmark.<name> --help``:
``throughput`` (GR2PO vs PPO vs raw stepping), ``before_after`` (two commits side by side),
``scaling`` (group size per sampler), ``torch_threads``, ``blas_threads``, ``latency`` (batch-1
deployment latency of the exported actor), ``envpool_fidelity`` (EnvPool's tasks against gymnasium's)
and ``learning_check`` (the small Pendulum comparison behind tests/test_learning.py).

Results are written under ``benchmarks/results/`` of the repository; ``benchmarks/README.md`` lists
the command behind every file there.
"""

from sb3_gr2po.benchmark.configs import Run, Suite, config_hash, load_suites, resolve_config

__all__ = ["Run", "Suite", "config_hash", "load_suites", "resolve_config"]
