import os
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


def _refuse_skip_in_ci(report) -> None:
    """In CI (``CI`` set) a skip fails unless it is for a missing CUDA GPU: .ci/run installs EnvPool and PostgreSQL,
    and every committed suite is complete, so a skip there would hide a broken install or a missing row."""
    if report.skipped and os.environ.get("CI") and not hasattr(report, "wasxfail") and "CUDA" not in str(report.longrepr):
        report.outcome = "failed"
        report.longrepr = f"skipped in CI (only a missing CUDA GPU may skip there): {report.longrepr}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _refuse_skip_in_ci(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _refuse_skip_in_ci(outcome.get_result())
