"""sb3-gr2po: GR2PO (Group Relative Return Policy Optimization) for Stable-Baselines3."""

from sb3_gr2po.common.normalization import NormalizingFlattenExtractor
from sb3_gr2po.common.version import package_version
from sb3_gr2po.export import export_onnx
from sb3_gr2po.gr2po import GR2PO

__version__ = package_version()

__all__ = ["GR2PO", "NormalizingFlattenExtractor", "__version__", "export_onnx"]
