"""benchmarks/relabel_rows.py: a row moves to the name whose configuration its hash proves, with its curve, or not at all."""

import csv
import importlib.util
from pathlib import Path

import pytest
from test_benchmark import _row

from sb3_gr2po.benchmark.configs import config_hash, resolve_config
from sb3_gr2po.benchmark.results import FIELDS, read_rows, suite_csv, write_curve

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "relabel_rows.py"
spec = importlib.util.spec_from_file_location("relabel_rows", SCRIPT)
assert spec is not None and spec.loader is not None
relabel_rows = importlib.util.module_from_spec(spec)
spec.loader.exec_module(relabel_rows)


def _suite(tmp_path: Path, rows: list[dict]) -> Path:
    path = suite_csv(tmp_path, "s")
    with open(path, "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return path


def _curve(tmp_path: Path, run_id: str, value: float) -> Path:
    path = tmp_path / "curves" / "s" / f"{run_id}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_curve(path, [{"timesteps": 10, "wall_s": 1.0, "train_return": value, "eval_return": value, "eval_std": 0.0}])
    return path


def test_rows_move_with_their_curves_only_where_the_hash_proves_the_new_name(tmp_path):
    proven = config_hash(resolve_config("gr2po", "constructor-raw-obs", "Pendulum-v1"))
    rows = [_row(env="Pendulum-v1", config="constructor-defaults", seed=seed, config_hash=h)
            for seed, h in ((1, proven), (2, "another"))]  # fmt: skip
    path = _suite(tmp_path, rows)
    curve = _curve(tmp_path, "Pendulum-v1__gr2po__constructor-defaults__seed1__1000", 5.0)
    assert relabel_rows.relabel(path, "gr2po", "constructor-defaults", "constructor-raw-obs") == 1
    assert [(r["seed"], r["config"]) for r in read_rows(path)] == [(1, "constructor-raw-obs"), (2, "constructor-defaults")]
    assert not curve.exists() and (curve.parent / "Pendulum-v1__gr2po__constructor-raw-obs__seed1__1000.csv").exists()


def test_a_relabel_that_would_duplicate_a_run_changes_nothing(tmp_path):
    proven = config_hash(resolve_config("gr2po", "constructor-raw-obs", "Pendulum-v1"))
    rows = [
        _row(env="Pendulum-v1", config="constructor-defaults", seed=3, config_hash=proven),
        _row(env="Pendulum-v1", config="constructor-defaults", seed=1, config_hash=proven),
        _row(env="Pendulum-v1", config="constructor-raw-obs", seed=1, config_hash=proven),  # already there
    ]
    path = _suite(tmp_path, rows)
    first = _curve(tmp_path, "Pendulum-v1__gr2po__constructor-defaults__seed3__1000", 1.0)
    before = path.read_bytes()
    with pytest.raises(SystemExit, match="is there already: relabelling would duplicate it"):
        relabel_rows.relabel(path, "gr2po", "constructor-defaults", "constructor-raw-obs")
    assert path.read_bytes() == before and first.exists()  # not even the first, clean row's curve moved
