"""The docs' typed copies of committed benchmark results (fidelity, scaling, latency, throughput, BLAS) state the files."""

import csv
import json
import re
import statistics
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _page(relative: str) -> str:
    return " ".join((ROOT / relative).read_text().split())


def _minus(text: str) -> str:
    return text.replace("-", "−")  # the pages' minus sign


def _int(value: float) -> str:
    """An integer with thousands commas, an exact .5 rounded up as the pages do (17,560.5 transitions/s → 17,561)."""
    return _minus(f"{Decimal(str(value)).quantize(Decimal(1), rounding=ROUND_HALF_UP):,}")


def _percent(fraction: float) -> str:
    return f"{fraction:.0%}".replace("%", " %")  # the pages' "66 %"


def _half_up(value: float, places: str = "0.01") -> str:
    """Round half up, as the page does for an exact tie (0.625 MiB → 0.63)."""
    return str(Decimal(str(value)).quantize(Decimal(places), rounding=ROUND_HALF_UP))


def _scaling() -> list[dict]:
    with (RESULTS / "scaling.csv").open() as f:
        rows = list(csv.DictReader(f))
    return [{k: v if k == "backend" else float(v) for k, v in row.items()} for row in rows]


def test_the_envpool_fidelity_returns_are_the_json():
    """docs/envpool.md's "Reward scale" bullet: EnvPool vs gymnasium mean ± SEM per task, from envpool_fidelity.json."""
    fidelity = json.loads((RESULTS / "envpool_fidelity.json").read_text())
    page = _page("docs/envpool.md")
    # the page gives returns in the hundreds or tens (HalfCheetah, Ant) without decimals, the others to one decimal
    places = {"Hopper": 1, "HalfCheetah": 0, "InvertedPendulum": 1, "Walker2d": 1, "Ant": 0, "Reacher": 1, "Swimmer": 1}
    for name, digits in places.items():
        r = fidelity[f"{name}-v5"]

        def shown(mean: float, sem: float, digits: int = digits) -> str:
            return _minus(f"{mean:.{digits}f} ± {sem:.{digits}f}")

        assert r["same_observation_shape"] and r["same_action_space"], name
        expected = f"{name} {shown(r['envpool_mean'], r['envpool_sem'])} vs {shown(r['gymnasium_mean'], r['gymnasium_sem'])}"
        assert expected in page, expected
    episodes = {name: r["episodes"] for name, r in fidelity.items()}
    short = sorted(name for name, n in episodes.items() if n != 200)
    assert short == ["HalfCheetah-v5", "Swimmer-v5"] and {episodes[n] for n in short} == {20}
    assert "200 episodes, 20 for HalfCheetah/Swimmer" in page


def test_the_scaling_table_is_the_csv():
    """docs/envpool.md's throughput-scaling table: each row rebuilt from benchmarks/results/scaling.csv."""
    page = _page("docs/envpool.md")
    rows = _scaling()
    assert len(rows) == 12
    for r in rows:
        cells = [
            r["backend"],
            f"{r['n_envs']:.0f}",
            _int(r["raw_fps"]),
            _int(r["gr2po_fps"]),
            _int(r["ppo_fps"]),
            _percent(r["gr2po_fps"] / r["raw_fps"]),
            f"{r['gr2po_fps'] / r['ppo_fps']:.2f}×",  # the fps quotient: the CSV's 3-digit ratio column would round twice
            f"{r['gr2po_us_per_transition']:.1f}",
        ]
        row = "| " + " | ".join(cells) + " |"
        assert row in page, row


def test_the_scaling_setup_is_the_log():
    """docs/envpool.md's scaling setup sentence (T·N, batch, epochs, actor, torch, cores): the header of scaling.log."""
    header = (RESULTS / "scaling.log").read_text().splitlines()[-1]
    found = re.fullmatch(
        r"# Hopper-v5, T\*N=(\d+), batch=(\d+), (\d+) epochs, (\d+)x(\d+), torch ([\d.]+)\+cpu, x86_64 (\d+) cores", header
    )
    assert found is not None, header
    rollout, batch, epochs, width, depth, torch, cores = found.groups()
    page = _page("docs/envpool.md")
    assert f"a rollout of T·N = {rollout} transitions" in page
    assert f"batch {batch}, {epochs} epochs, {width}×{depth} actor" in page
    assert f"{cores}-core x86-64 CPU, no GPU; envpool 1.2.5, torch {torch}," in page
    for r in _scaling():
        assert r["n_envs"] * (int(rollout) // r["n_envs"]) == int(rollout)  # T·N fixed for every N


def test_the_scaling_buffer_memory_is_the_csv():
    """docs/envpool.md's rollout-buffer MiB figures (0.97, 0.63, 7.75 at T = 64, N = 1024): scaling.csv's buffer columns."""
    page = _page("docs/envpool.md")
    rows = _scaling()
    gym = [r for r in rows if r["backend"] != "EnvPool"]
    pool = [r for r in rows if r["backend"] == "EnvPool"]
    for group, where in ((gym, "with DummyVecEnv/SubprocVecEnv"), (pool, "with EnvPool")):
        shown = {_half_up(r["ppo_buffer_mib"]) for r in group}  # PPO's buffer is the same at every N
        assert len(shown) == 1, (where, shown)
        assert f"{shown.pop()} MiB {where}" in page, where
    # GR2PO's adds its per-index statistics: T = 8192 / N float64 values (the CSV rounds to 0.001 MiB)
    for r in rows:
        extra = r["gr2po_buffer_mib"] - r["ppo_buffer_mib"]
        assert abs(extra - 8192 // r["n_envs"] * 8 / 2**20) <= 0.0011, r
    assert "GR2PO's the same plus its per-index group statistics, T float64 values (8 KiB at N = 8, where T = 1,024)" in page
    # linear in T·N: 64 · 1024 transitions are 8 of the CSV's 8192-transition float64 buffers
    per_rollout = {r["ppo_buffer_mib"] for r in gym}
    assert len(per_rollout) == 1
    assert f"{per_rollout.pop() * 64 * 1024 / 8192:.2f} MiB for T = 64, N = 1024" in page


def test_the_scaling_goals_are_the_csv():
    """docs/envpool.md's "Against the goals" bullets: every ratio, percentage and µs figure computed from scaling.csv."""
    page = _page("docs/envpool.md")
    rows = _scaling()
    at = {(r["backend"], int(r["n_envs"])): r for r in rows}
    big, small = (128, 512, 1024), (8, 32)

    def pool_over_dummy(n: int) -> str:
        return f"{at['EnvPool', n]['gr2po_fps'] / at['DummyVecEnv', n]['gr2po_fps']:.2f}× at {n}"

    assert f"({', '.join(pool_over_dummy(n) for n in big)})" in page
    assert f"({', '.join(pool_over_dummy(n) for n in small)})" in page
    assert all(at["EnvPool", n]["gr2po_fps"] > 2 * at["DummyVecEnv", n]["gr2po_fps"] for n in big)

    pool = [r for r in rows if r["backend"] == "EnvPool"]
    share = [r["gr2po_fps"] / r["raw_fps"] for r in pool]
    above = [_percent(s).removesuffix(" %") for s in share[1:]]
    assert all(s >= 0.6 for s in share)
    assert f"({_percent(share[0])} at N = 8, {min(above, key=int)}–{max(above, key=int)} % above)" in page

    dummy = [r["gr2po_us_per_transition"] for r in rows if r["backend"] == "DummyVecEnv"]
    mean = statistics.mean(dummy)
    low, high = min(dummy) / mean - 1, max(dummy) / mean - 1
    assert low >= -0.15 and high <= 0.15
    spread = f"({min(dummy):.1f}–{max(dummy):.1f} µs, {_minus(_percent(low))}/+{_percent(high)} around the mean)"
    assert spread in page, spread
    first, last = pool[0]["gr2po_us_per_transition"], pool[-1]["gr2po_us_per_transition"]
    assert f"falls from {first:.1f} to {last:.1f} µs" in page
    assert f"({1e6 / pool[0]['raw_fps']:.0f} → {1e6 / pool[-1]['raw_fps']:.0f} µs)" in page

    added = [1e6 / r["gr2po_fps"] - 1e6 / r["raw_fps"] for r in pool]
    later = [round(a) for a in added[1:]]
    assert f"is {min(later)}–{max(later)} µs per transition from N = 32 on, but {added[0]:.0f} µs at N = 8" in page

    over_ppo = [float(f"{r['gr2po_fps'] / r['ppo_fps']:.1f}") for r in pool]
    assert f"on EnvPool GR2PO stays {min(over_ppo)}–{max(over_ppo)}× faster than PPO" in page


def test_the_latency_table_is_latency_md():
    """docs/deployment.md's latency table and its footnote: the rows of benchmarks/results/latency.md."""
    page = _page("docs/deployment.md")
    lines = [line.strip() for line in (RESULTS / "latency.md").read_text().splitlines() if line.strip()]
    rows = [line for line in lines if line.startswith("|")]
    assert len(rows) == 10  # header, rule, 8 actors
    for line in lines:
        assert " ".join(line.split()) in page, line
    for row in rows[2:]:  # the file's own last column is its predict and onnxruntime columns' quotient
        cells = [c.strip() for c in row.strip("|").split("|")]
        predict, ort = (float(cells[i].split(" ± ")[0]) for i in (4, 6))
        assert cells[-1] == f"{predict / ort:.1f}×", row


def _hopper_latency() -> dict[str, tuple[float, float]]:
    for line in (RESULTS / "latency.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[:2] == ["Hopper", "64x64"]:
            names = ("predict", "torch", "onnxruntime", "identity")
            return {n: tuple(float(x) for x in cells[4 + i].split(" ± ")) for i, n in enumerate(names)}
    raise AssertionError("latency.md lost its Hopper 64x64 row")


def test_the_latency_targets_are_latency_md():
    """docs/deployment.md's paragraph on the targets (14.3×, 8.29, 5.13, 3.2 µs, the misses): latency.md's Hopper 64x64 row."""
    page = _page("docs/deployment.md")
    hopper = _hopper_latency()
    predict, ort, identity = hopper["predict"][0], hopper["onnxruntime"][0], hopper["identity"][0]
    speedup = predict / ort
    assert f"onnxruntime is **{speedup:.1f}×** faster than `predict`" in page
    assert f"(goal 15×, requirement 3×: met; goal missed by {_percent(1 - speedup / 15)})" in page
    assert 3 <= speedup < 15 and ort > 8
    assert f"takes **{ort:.2f} µs** (goal ≤ 8 µs: missed by {ort - 8:.1f} µs)" in page
    assert f"is {identity:.2f} µs, so the actor itself" in page
    assert f"costs {ort - identity:.1f} µs." in page


def test_the_benchmarks_readme_latency_is_latency_md():
    """benchmarks/README.md's latency paragraph (8.29 ± 0.03, 118.4 ± 3.5, 14.3×, 5.13, 3.2): latency.md's Hopper 64x64 row."""
    page = _page("benchmarks/README.md")
    hopper = _hopper_latency()
    (predict, predict_std), (ort, ort_std), (identity, _) = hopper["predict"], hopper["onnxruntime"], hopper["identity"]
    expected = (
        f"onnxruntime {ort:.2f} ± {ort_std:.2f} µs vs `predict` {predict:.1f} ± {predict_std:.1f} µs ({predict / ort:.1f}×), "
        f"identity floor {identity:.2f} µs (gap {ort - identity:.1f} µs)"
    )
    assert expected in page, expected
    version = re.search(r"onnxruntime ([\d.]+) \(", (RESULTS / "latency.md").read_text())
    assert version is not None
    assert f"onnxruntime {version.group(1)})" in page


def test_the_benchmarks_readme_throughput_table_is_the_json():
    """benchmarks/README.md's throughput table, its settings header and machine line: throughput_{halfcheetah,hopper}.json."""
    page = _page("benchmarks/README.md")
    for name, bold in (("halfcheetah", True), ("hopper", False)):
        r = json.loads((RESULTS / f"throughput_{name}.json").read_text())
        args, settings, median = r["command_args"], r["settings"], r["fps_median"]
        for label, rounds in r["fps_per_round"].items():
            assert len(rounds) == args["rounds"] and statistics.median(rounds) == median[label], (name, label)
        header = (
            f"| env ({args['n_envs']} envs, T={settings['n_steps']}, batch {settings['batch_size']}, "
            f"{settings['n_epochs']} epochs) | raw transitions/s |"
        )
        assert header in page, header
        assert settings["net_arch"] == [64, 64] and settings["target_kl"] is None and args["threads"] == 1

        def strong(text: str, bold: bool = bold) -> str:
            return f"**{text}**" if bold else text

        cells = [
            args["env"],
            _int(median["raw"]),
            _int(median["gr2po"]),
            _int(median["ppo"]),
            strong(f"{r['gr2po_over_ppo']:.2f}×"),
            strong(_percent(r["gr2po_over_raw"])),
            _percent(r["ppo_over_raw"]),
        ]
        row = "| " + " | ".join(cells) + " |"
        assert row in page, row
        v, machine = r["versions"], r["machine"]
        assert (
            f"Machine: the project's {machine['cpu_count']}-core {machine['processor'].replace('_', '-')} CI machine "
            "(no GPU), "
            f"Python {v['python']}, torch {v['torch']}, stable-baselines3 {v['stable_baselines3']}," in page
        )
        assert f"sb3-gr2po {v['sb3_gr2po']};" in page
        transitions = args["rollouts"] * args["n_envs"] * settings["n_steps"]
        assert f"Each round is {args['rollouts']} rollouts + {args['rollouts']} updates ({transitions:,} transitions)" in page
        assert f"the medians over {args['rounds']} rounds" in page
    hopper = json.loads((RESULTS / "throughput_hopper.json").read_text())
    assert f"PPO already runs at {_percent(hopper['ppo_over_raw'])} of raw stepping" in page
    assert f"GR2PO at {_percent(hopper['gr2po_over_raw'])} of raw" in page
    ceiling = 1 / hopper["ppo_over_raw"]  # a learner that cost nothing would run at raw speed
    assert f"the ceiling would be 1/{hopper['ppo_over_raw']:.3f} = {ceiling:.2f}×" in page


def test_the_blas_thread_rollout_times_are_the_json():
    """benchmarks/README.md's BLAS-threads sentence (1.27 s vs 1.85 s, 1.46×), docs/envpool.md's 1.46×: blas_threads.json."""
    blas = json.loads((RESULTS / "blas_threads.json").read_text())
    one, default = blas["rollout_seconds"]["blas_1_thread"], blas["rollout_seconds"]["blas_default_threads"]
    assert statistics.median(one) == blas["median"]["blas_1_thread"]
    assert statistics.median(default) == blas["median"]["blas_default_threads"]
    ratio = statistics.median(default) / statistics.median(one)
    assert abs(ratio - blas["default_over_limited"]) < 1e-12
    readme = _page("benchmarks/README.md")
    n = blas["command_args"]["n_envs"]
    assert f"EnvPool Hopper-v5 (N = {n}, T = 64)" in readme
    expected = f"median {statistics.median(one):.2f} s vs {statistics.median(default):.2f} s per rollout ({ratio:.2f}×)"
    assert expected in readme, expected
    envpool = _page("docs/envpool.md")
    assert f"at N = {n} they take {ratio:.2f}× as long with OpenBLAS's default threads" in envpool


def test_the_share_of_raw_stepping_against_ppo_is_the_csv():
    """docs/envpool.md's "Against PPO" bullet: PPO's and GR2PO's share of raw stepping on DummyVecEnv, from scaling.csv."""
    page = _page("docs/envpool.md")
    dummy = sorted((r for r in _scaling() if r["backend"] == "DummyVecEnv"), key=lambda r: r["n_envs"])
    ppo = [r["ppo_fps"] / r["raw_fps"] for r in dummy]
    gr2po = [r["gr2po_fps"] / r["raw_fps"] for r in dummy]
    assert ppo == sorted(ppo), "PPO's share grows with N"
    assert (
        f"PPO's share of raw stepping grows from {ppo[0]:.0%} to {ppo[-1]:.0%} while GR2PO's stays between"
        f" {min(gr2po):.0%} and {max(gr2po):.0%}".replace("%", " %")
        in page
    )


def test_the_mujoco_versions_paragraph_is_the_json_and_the_rows():
    """docs/envpool.md's "The `mujoco` package across the rows": the versions the rows record, and the trajectory
    comparison of benchmarks/mujoco_versions.py."""
    import collections

    page = _page("docs/envpool.md")
    seen: dict[tuple[str, str, str, str], set[str]] = collections.defaultdict(set)
    for path in RESULTS.glob("*.csv"):
        with open(path) as handle:
            for row in csv.DictReader(handle):
                found = re.search(r"mujoco=(\S+)", row.get("versions") or "")
                if found:
                    seen[path.stem, row["algo"], row["config"], row["env"]].add(found[1])
    versions = sorted(set().union(*seen.values()))
    assert versions == ["4.0.1", "4.1.0", "4.2.0"]
    assert "`mujoco` 4.0.1, 4.1.0 or 4.2.0 (each row's `versions` column says which; some entries mix them)" in page
    assert any(len(v) > 1 for v in seen.values())
    report = json.loads((RESULTS / "mujoco_versions.json").read_text())
    assert report["reference"] == "4.2.0" and report["steps"] == 1000 and "sequence of 1,000 uniform random actions" in page
    newer, older = report["versions"]["4.1.0"], report["versions"]["4.0.1"]
    assert len(newer) == 6 and all(task["bitwise_equal"] for task in newer.values())
    assert "4.1.0 gives bitwise the trajectories of 4.2.0 on all six" in page
    equal = [env for env, task in older.items() if task["bitwise_equal"]]
    assert equal == ["InvertedPendulum-v5", "Humanoid-v5"] and "and 4.0.1 on InvertedPendulum and Humanoid" in page
    parted = {env: task for env, task in older.items() if not task["bitwise_equal"]}
    first = max(task["first_step_difference"] for task in parted.values())
    assert f"after the first step by at most {first:.1e}" in page
    calm, chaotic = ("Hopper-v5", "Walker2d-v5"), ("HalfCheetah-v5", "Ant-v5")
    assert set(parted) == {*calm, *chaotic}
    assert all(parted[env]["max_difference"] < 1e-12 for env in calm) and "below 1e-12 over the 1,000 steps" in page
    steps = [parted[env]["first_step_above"]["0.01"] for env in chaotic]
    assert f"on HalfCheetah and Ant (above 0.01 after {steps[0]} and {steps[1]} steps)" in page


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped (not - or _), spaces to hyphens."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def test_every_relative_link_and_anchor_in_the_docs_resolves():
    """README.md, benchmarks/README.md and docs/*.md: each relative link names a committed file, each #anchor a heading."""
    root = RESULTS.parents[1]
    pages = [root / "README.md", root / "benchmarks" / "README.md", *sorted((root / "docs").glob("*.md"))]
    assert _slug("## Fidelity: EnvPool's v5 tasks vs gymnasium's".lstrip("# ")) == "fidelity-envpools-v5-tasks-vs-gymnasiums"
    broken = []
    for page in pages:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.DOTALL)  # code blocks hold no links
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):  # http(s), mailto
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                broken.append(f"{page.relative_to(root)}: {target} (no such file)")
                continue
            if anchor and file.suffix == ".md":
                headings = {_slug(line.lstrip("#")) for line in file.read_text().splitlines() if line.startswith("#")}
                if anchor not in headings:
                    broken.append(f"{page.relative_to(root)}: {target} (no such heading)")
    assert not broken, "\n".join(broken)
