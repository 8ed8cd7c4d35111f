import warnings

import pytest
import torch as th


@pytest.fixture(autouse=True, scope="session")
def _quiet_and_single_threaded():
    # 2-core CI: one torch thread keeps the many tiny forwards of the tests fast and predictable.
    th.set_num_threads(1)
    warnings.filterwarnings("ignore", message=".*settotalmass.*")
