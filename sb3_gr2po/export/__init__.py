"""Deployment: ONNX export of the actor with its observation normalisation, and its verification."""

from sb3_gr2po.export.loading import (
    ExportError,
    algorithm_class,
    find_zoo_model,
    find_zoo_run,
    load_model,
    load_vec_normalize,
    zoo_vec_normalize_path,
)
from sb3_gr2po.export.onnx_export import DeterministicActor, export_onnx, ort_session
from sb3_gr2po.export.verification import in_raw_units, sample_observations, verify

__all__ = [
    "DeterministicActor",
    "ExportError",
    "algorithm_class",
    "export_onnx",
    "find_zoo_model",
    "find_zoo_run",
    "in_raw_units",
    "load_model",
    "load_vec_normalize",
    "ort_session",
    "sample_observations",
    "verify",
    "zoo_vec_normalize_path",
]
