"""
Give finished rows the name of the configuration they ran, when a configuration was renamed or split.

A row's ``config_hash`` is the hash of every setting of its run. When a default changes, a configuration that
named it (``gr2po/constructor-defaults``) no longer means what its earlier rows ran; if a new configuration
reproduces those settings exactly (``gr2po/constructor-raw-obs``: the same hash), its name is the truthful
label for them. This moves such rows, and their curves, to the new name, and refuses any row whose hash is not
the new configuration's hash on its task: nothing but the name changes, and only where the hash proves it.

    python benchmarks/relabel_rows.py --algo gr2po --from constructor-defaults --to constructor-raw-obs \\
        benchmarks/results/defaults-1m.csv benchmarks/results/candidates-1m.csv ...
"""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

from sb3_gr2po.benchmark.configs import config_hash, resolve_config
from sb3_gr2po.benchmark.results import locked, write_atomic


def relabel(path: Path, algo: str, old: str, new: str) -> int:
    """:return: the rows relabelled in the suite CSV ``path`` (its curves, in ``curves/<suite>/``, moved with them)"""
    with locked(path):  # the runner appends under this lock: no row is lost to a concurrent run
        return _relabel(path, algo, old, new)


def _relabel(path: Path, algo: str, old: str, new: str) -> int:
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        fields = list(reader.fieldnames or [])
        rows = list(reader)
    curves = path.parent / "curves" / path.stem
    moves: list[tuple[dict[str, str], Path, Path]] = []  # (row, its curve, the curve's new path): checked, then done
    for row in rows:
        if row["algo"] != algo or row["config"] != old:
            continue
        expected = config_hash(resolve_config(algo, new, row["env"]))
        if row["config_hash"] != expected:
            continue  # made with the renamed configuration's new settings (or another earlier one): stays
        old_id = f"{row['env']}__{algo}__{old}__seed{row['seed']}__{row['timesteps']}"
        new_id = f"{row['env']}__{algo}__{new}__seed{row['seed']}__{row['timesteps']}"
        # its curve: <run_id>@<hash>.csv once a later row of the old name was recorded, else <run_id>.csv
        stale = curves / f"{old_id}@{row['config_hash']}.csv"
        later = any(
            other is not row
            and other["config"] == old
            and other["config_hash"] != row["config_hash"]
            and (other["env"], other["seed"], other["timesteps"]) == (row["env"], row["seed"], row["timesteps"])
            for other in rows
        )
        same_run = ("env", "seed", "timesteps", "config_hash")
        if any(other["config"] == new and all(other[k] == row[k] for k in same_run) for other in rows):
            raise SystemExit(f"{path}: {new_id} ({row['config_hash']}) is there already: relabelling would duplicate it")
        if (curves / f"{new_id}.csv").exists():
            raise SystemExit(
                f"{curves / new_id}.csv exists (another row's curve, or one left without a row): move it aside before "
                f"relabelling {old_id}, whose curve would replace it"
            )
        moves.append((row, stale if stale.exists() or later else curves / f"{old_id}.csv", curves / f"{new_id}.csv"))
    for row, curve, target in moves:
        if curve.exists():
            curve.rename(target)
        row["config"] = new
    moved = len(moves)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(path, text.getvalue().encode())
    return moved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", required=True)
    parser.add_argument("--from", dest="old", required=True, help="the configuration's old name")
    parser.add_argument("--to", dest="new", required=True, help="the configuration whose hash the rows carry")
    parser.add_argument("csvs", nargs="+", type=Path)
    args = parser.parse_args()
    for path in args.csvs:
        print(f"{path}: {relabel(path, args.algo, args.old, args.new)} rows relabelled {args.old} -> {args.new}")


if __name__ == "__main__":
    main()
