import warnings

import pytest
import torch as th

from sb3_gr2po.common.mujoco_warnings import route_mujoco_warnings


@pytest.fixture(autouse=True, scope="session")
def _quiet_and_single_threaded():
    # 2-core CI: one torch thread keeps the many tiny forwards of the tests fast and predictable.
    th.set_num_threads(1)
    # MuJoCo's settotalmass deprecation (gymnasium's half_cheetah.xml) as a Python warning, not MUJOCO_LOG.TXT
    route_mujoco_warnings()
    warnings.filterwarnings("ignore", message=".*settotalmass.*")
