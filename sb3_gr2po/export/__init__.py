"""Deployment: ONNX export of the actor with its observation normalisation."""

from sb3_gr2po.export.onnx_export import DeterministicActor, export_onnx, ort_session

__all__ = ["DeterministicActor", "export_onnx", "ort_session"]
