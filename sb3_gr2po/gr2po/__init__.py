from sb3_gr2po.gr2po.gr2po import GR2PO
from sb3_gr2po.gr2po.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["GR2PO", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
