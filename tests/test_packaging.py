"""A regular (non-editable) wheel install: the .pth hook, the shipped yml and the zoo, from elsewhere."""

import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_install_registers_with_the_zoo(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(ROOT)], check=True)
    (wheel,) = wheels.glob("sb3_gr2po-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())  # fmt: skip
    assert (site / "sb3_gr2po_zoo.pth").is_file() and (site / "zoo_plugins" / "hyperparams" / "gr2po.yml").is_file()
    # the dependencies from this interpreter's site-packages, as a plain path (its .pth files stay inert)
    (site / "zz_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    train = [str(python), "-m", "rl_zoo3.train", "--algo", "gr2po", "--env", "CartPole-v1", "-n", "512", "-f", "logs"]
    out = subprocess.run([*train, "--eval-freq", "-1"], cwd=work, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"Loading hyperparameters from: {site / 'zoo_plugins' / 'hyperparams' / 'gr2po.yml'}" in out.stdout
    assert (work / "logs" / "gr2po" / "CartPole-v1_1" / "CartPole-v1.zip").is_file()
