"""The README's quick start runs as written."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_readme_quick_start_runs(tmp_path, monkeypatch):
    block = re.search(r"## Quick start\n\n```python\n(.*?)```", README.read_text(), re.S)
    assert block is not None, "README lost its quick-start block"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(block.group(1), "README.md quick start", "exec"), namespace)
    assert (tmp_path / "gr2po_cartpole.zip").is_file()
    assert namespace["action"].shape == (16,)
