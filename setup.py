"""
Only what pyproject.toml cannot say: install ``sb3_gr2po_zoo.pth`` at the root of site-packages
(regular and editable installs), so ``python -m rl_zoo3.train --algo gr2po`` works with no flag.
Everything else is in pyproject.toml.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.editable_wheel import editable_wheel

PTH = Path("zoo_plugins") / "sb3_gr2po_zoo.pth"


class BuildPyWithPth(build_py):
    """build_py, plus the start-up hook's .pth at the wheel's root (editable wheels included)."""

    def run(self) -> None:
        super().run()
        self.copy_file(str(PTH), str(Path(self.build_lib) / PTH.name), preserve_mode=False)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        return [*super().get_outputs(include_bytecode), str(Path(self.build_lib) / PTH.name)]


class EditableWheelWithPth(editable_wheel):
    """editable_wheel only keeps package files from build_lib: put the .pth in the wheel itself."""

    def _run_build_commands(self, dist_name, unpacked_wheel, build_lib, tmp_dir):  # type: ignore[no-untyped-def]
        result = super()._run_build_commands(dist_name, unpacked_wheel, build_lib, tmp_dir)
        shutil.copy(PTH, Path(unpacked_wheel) / PTH.name)
        return result


setup(cmdclass={"build_py": BuildPyWithPth, "editable_wheel": EditableWheelWithPth})
