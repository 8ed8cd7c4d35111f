"""
Benchmark runner of sb3-gr2po: ``python -m sb3_gr2po.benchmark`` (see its ``--help``).

Suites and configurations are declared in ``suites.yml`` beside this file; results go to
``benchmarks/results/<suite>.csv`` (one row per finished run) and ``docs/benchmark.md``.
"""

from sb3_gr2po.benchmark.configs import Run, Suite, config_hash, load_suites, resolve_config

__all__ = ["Run", "Suite", "config_hash", "load_suites", "resolve_config"]
