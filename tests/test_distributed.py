"""A GR2PO group spread over two gloo processes on loopback is the same algorithm as one process holding it."""

from __future__ import annotations

import inspect
import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from distributed_worker import CASES, GROUP, STEPS, run, synthetic_rollout
from stable_baselines3.common.running_mean_std import RunningMeanStd

from sb3_gr2po import GR2PO
from sb3_gr2po.common.normalization import NormalizingFlattenExtractor
from sb3_gr2po.distributed.group import bytes_per_update

HERE = Path(__file__).resolve().parent


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def rank_env(rank: int, world: int, port: int) -> dict[str, str]:
    """What torchrun sets for each worker."""
    return {**os.environ, "RANK": str(rank), "LOCAL_RANK": str(rank), "WORLD_SIZE": str(world),
            "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(port), "PYTHONWARNINGS": "ignore",
            "OMP_NUM_THREADS": "1"}  # fmt: skip


@pytest.fixture(scope="module")
def two_ranks(tmp_path_factory) -> list[dict[str, np.ndarray]]:
    out = tmp_path_factory.mktemp("ranks")
    port = free_port()
    workers = [
        subprocess.Popen(
            [sys.executable, str(HERE / "distributed_worker.py"), str(out)],
            env=rank_env(rank, 2, port),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for rank in range(2)
    ]
    try:
        for worker in workers:
            output, _ = worker.communicate(timeout=300)
            assert worker.returncode == 0, output[-3000:]
    finally:
        for worker in workers:
            worker.kill()
    return [dict(np.load(out / f"rank{rank}.npz")) for rank in range(2)]


@pytest.mark.parametrize("case, target_kl, learning_rate, options", CASES, ids=[case[0] for case in CASES])
def test_two_halves_give_the_advantages_and_weights_of_the_whole_group(two_ranks, case, target_kl, learning_rate, options):
    single = run(0, 1, target_kl, learning_rate, **options)
    halves = np.concatenate([two_ranks[rank][f"{case}_advantages"] for rank in range(2)], axis=1)
    assert halves.shape == single["advantages"].shape == (16, GROUP)
    np.testing.assert_allclose(halves, single["advantages"], atol=1e-6, rtol=0)
    assert np.abs(single["advantages"]).max() > 0.5  # not a degenerate (flat) group
    for rank in range(2):
        np.testing.assert_allclose(two_ranks[rank][f"{case}_weights"], single["weights"], atol=1e-5, rtol=0)
        assert int(two_ranks[rank][f"{case}_n_updates"]) == int(single["n_updates"])
    # The update moved the weights (a test of equal weights must not pass by nothing changing).
    assert np.abs(single["weights"] - single["initial"]).max() > 1e-4
    if case == "kl_stop":  # the early stop cut the second epoch on both ranks and on the single process
        assert int(single["n_updates"]) < 2


def test_the_halves_advantages_differ_from_each_halfs_own_zscore(two_ranks):
    # Against a plausible bug: each rank z-scoring only its own 4 envs.
    from sb3_gr2po.common.advantages import discounted_returns, episode_ends_from_starts, group_zscore

    data = synthetic_rollout()
    returns = discounted_returns(data["rewards"].astype(np.float64), episode_ends_from_starts(data["episode_starts"]), 0.99)
    local, _ = group_zscore(returns[:, :4], 1e-8)
    clip = inspect.signature(GR2PO.__init__).parameters["advantage_clip"].default  # the worker's: it sets none
    assert clip is not None
    assert np.abs(np.clip(local, -clip, clip) - two_ranks[0]["plain_advantages"]).max() > 0.1


def test_the_policy_s_observation_statistics_are_those_of_the_whole_group(two_ranks):
    """NormalizingFlattenExtractor across ranks: every rank's statistics are the whole rollout's, as on one process."""
    observations = synthetic_rollout()["observations"].astype(np.float64).reshape(-1, 3)
    whole = np.concatenate([observations.mean(axis=0), observations.var(axis=0), [STEPS * GROUP]])
    single = run(0, 1, None, 3e-4, policy_kwargs={"features_extractor_class": NormalizingFlattenExtractor})
    np.testing.assert_allclose(single["obs_stats"], whole, rtol=1e-12, atol=1e-12)
    own_half = synthetic_rollout()["observations"][:, :4].astype(np.float64).reshape(-1, 3)
    assert np.abs(own_half.mean(axis=0) - whole[:3]).max() > 0.01  # a rank's own half would be a different answer
    for rank in range(2):
        np.testing.assert_allclose(two_ranks[rank]["obs_normalizer_obs_stats"], whole, rtol=1e-12, atol=1e-12)


def test_one_ranks_broken_policy_undoes_the_update_on_every_rank(two_ranks):
    """Only rank 1's updated policy samples NaN: the ranks' vote makes both undo the update and restore their weights."""
    for rank in range(2):
        assert bool(two_ranks[rank]["broken_undone"]) and bool(two_ranks[rank]["broken_restored"]), rank


def test_vecnormalize_statistics_merge_to_those_of_all_the_data(two_ranks):
    rng = np.random.default_rng(7)
    batches = [rng.normal(loc=mean, size=(40 + 10 * r, 3)) for r, mean in enumerate((1.0, -2.0))]
    reference = RunningMeanStd(shape=(3,))
    reference.update(np.full((5, 3), 0.5))
    reference.update(np.concatenate(batches))
    expected = np.concatenate([reference.mean, reference.var, [reference.count]])
    for rank in range(2):
        np.testing.assert_allclose(two_ranks[rank]["running_stats"], expected, rtol=1e-10, atol=1e-12)


def _train_command(out: Path, *extra: str) -> list[str]:
    hyperparams = ["n_steps=256", "batch_size=256", "n_epochs=1"]
    return [sys.executable, "-m", "sb3_gr2po.distributed", "--env", "Pendulum-v1", "--n-envs", "2", "--out", str(out),
            "--normalize", "--timeout", "20", "--backend", "gloo", "--hyperparams", *hyperparams, *extra]  # fmt: skip


def test_a_killed_rank_stops_the_others_with_a_clear_error_and_the_checkpoint_is_intact(tmp_path):
    port = free_port()
    command = _train_command(tmp_path, "-n", "10000000", "--save-freq", "1024")
    ranks = [subprocess.Popen(command, env=rank_env(rank, 2, port), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, cwd=tmp_path) for rank in range(2)]  # fmt: skip
    try:
        checkpoints = tmp_path / "checkpoints"
        deadline = time.monotonic() + 240
        while not any(checkpoints.glob("rl_model_*_steps.zip")) and time.monotonic() < deadline:
            assert ranks[0].poll() is None, ranks[0].communicate()[1][-3000:]
            time.sleep(0.2)
        assert any(checkpoints.glob("rl_model_*_steps.zip")), "rank 0 saved no checkpoint"
        time.sleep(0.7)  # somewhere inside a rollout
        ranks[1].send_signal(signal.SIGKILL)
        started = time.monotonic()
        try:
            _, stderr = ranks[0].communicate(timeout=120)
        except subprocess.TimeoutExpired:
            pytest.fail("rank 0 hung after rank 1 died")
        assert ranks[0].returncode != 0
        assert "another rank of the group died or did not answer" in stderr, stderr[-3000:]
        assert time.monotonic() - started < 60
    finally:
        for rank in ranks:
            rank.kill()
            rank.communicate()
    # The last checkpoint loads as a plain GR2PO model, with the whole group's transition count.
    last = max(checkpoints.glob("rl_model_*_steps.zip"), key=lambda path: int(path.stem.split("_")[2]))
    steps = int(last.stem.split("_")[2])
    model = GR2PO.load(last)
    assert type(model) is GR2PO and not hasattr(model, "timings")  # a plain GR2PO file
    assert model.num_timesteps == steps and steps % (2 * 2 * 256) == 0  # whole rollouts of the 4-env group
    with open(checkpoints / f"rl_model_vecnormalize_{steps}_steps.pkl", "rb") as handle:
        checkpoint_stats = pickle.load(handle)
    assert checkpoint_stats.obs_rms.count >= steps  # the group's statistics (merged), not rank 0's half
    # ... and a run resumes from it on another world size (one rank with 2 envs), to exactly -n.
    resume = subprocess.run(
        [*_train_command(tmp_path / "resumed", "-n", str(steps + 1024), "--resume", str(last), "--eval-freq", "512",
                         "--eval-episodes", "2")],
        env=rank_env(0, 1, free_port()), capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert resume.returncode == 0, resume.stderr[-3000:]
    resumed = GR2PO.load(tmp_path / "resumed" / "model.zip")
    assert resumed.num_timesteps == steps + 1024
    # rank 0 evaluated (at a rollout start) and kept the best model with the statistics it was evaluated with
    assert (tmp_path / "resumed" / "eval" / "evaluations.npz").is_file()
    assert (tmp_path / "resumed" / "best" / "best_model.zip").is_file()
    assert (tmp_path / "resumed" / "best" / "vecnormalize.pkl").is_file()
    with open(tmp_path / "resumed" / "vecnormalize.pkl", "rb") as handle:
        assert pickle.load(handle).obs_rms.count >= checkpoint_stats.obs_rms.count + 1024  # continued, not restarted
    # The payload all-reduced per update is what bytes_per_update computes (Pendulum: 3 observations normalised).
    summary = json.loads((tmp_path / "resumed" / "summary.json").read_text())
    assert summary["world_size"] == 1 and summary["group_size"] == 2
    minibatch_steps = summary["n_epochs"] * summary["n_steps"] * summary["group_size"] // summary["batch_size"]
    # the default target_kl (0.1) all-reduces the KL at every minibatch; one epoch of 2 minibatches never reaches its stop
    assert summary["target_kl"] == 0.1
    expected = bytes_per_update(
        summary["n_steps"], minibatch_steps, summary["parameters"], normalized_observation_size=3, target_kl=True
    )
    assert summary["bytes_reduced_per_update"] == expected


def test_the_actor_s_own_normaliser_is_counted_in_the_bytes_per_update(tmp_path):
    """Without VecNormalize the actor normalises (normalize_observations="auto"): its statistics are all-reduced too."""
    code = (
        "import json; from stable_baselines3.common.env_util import make_vec_env\n"
        "from sb3_gr2po.distributed import DistributedGR2PO, init_group\n"
        "model = DistributedGR2PO('MlpPolicy', make_vec_env('Pendulum-v1', n_envs=2), group=init_group('gloo'),\n"
        "                         n_steps=64, batch_size=64, n_epochs=1, target_kl=None, seed=0)\n"
        "model.learn(128)\n"
        "print(json.dumps({'kind': type(model.policy.features_extractor).__name__, 'bytes': model.timings[-1][2],\n"
        "                  'parameters': sum(p.numel() for p in model.policy.parameters())}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=rank_env(0, 1, free_port()), capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    run = json.loads(out.stdout.strip().splitlines()[-1])
    assert run["kind"] == "NormalizingFlattenExtractor"
    computed = bytes_per_update(64, 2, run["parameters"], policy_normalized_observation_size=3)  # 2 minibatches of 64
    assert run["bytes"] == computed
    assert computed - bytes_per_update(64, 2, run["parameters"]) == (1 + 2 * 3) * 8


def _n_envs_of(rank: int, command: list[str]) -> list[str]:
    at = command.index("--n-envs") + 1
    return [*command[:at], str(2 + rank), *command[at + 1 :]]


def _net_arch_of(rank: int, command: list[str]) -> list[str]:
    at = command.index("n_epochs=1") + 1
    return [*command[:at], f"policy_kwargs=dict(net_arch=[{16 * (2 - rank)}])", *command[at:]]  # rank 0 sends more


def _activation_of(rank: int, command: list[str]) -> list[str]:
    at = command.index("n_epochs=1") + 1
    return [*command[:at], *(["policy_kwargs=dict(activation_fn=nn.ReLU)"] if rank == 1 else []), *command[at:]]


@pytest.mark.parametrize(
    ("differ", "named"),
    [(_n_envs_of, "['n_envs'"), (_net_arch_of, "['policy parameters'"), (_activation_of, "['policy layout']")],
)
def test_ranks_with_different_settings_all_refuse(tmp_path, differ, named):
    """Before any collective that would hang or fail on another size (the first: broadcasting rank 0's weights)."""
    port = free_port()
    ranks = [
        subprocess.Popen(differ(rank, _train_command(tmp_path / f"r{rank}", "-n", "4096")),
                         env=rank_env(rank, 2, port), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for rank in range(2)
    ]  # fmt: skip
    try:
        outputs = [rank.communicate(timeout=180) for rank in ranks]
    finally:
        for rank in ranks:
            rank.kill()
    for rank, (_, stderr) in zip(ranks, outputs, strict=True):
        assert rank.returncode != 0
        assert f"the ranks of the group disagree on {named}" in stderr, stderr[-2000:]


def pretend_to_be_a_rank(monkeypatch, rank: int, world_size: int) -> None:
    """torch.distributed as rank ``rank`` of ``world_size`` processes sees it, for what needs no collective."""
    import sb3_gr2po.distributed.group as group_module

    for name, value in {"is_available": True, "is_initialized": True, "get_world_size": world_size, "get_rank": rank}.items():
        monkeypatch.setattr(group_module.dist, name, lambda value=value: value)
    monkeypatch.setattr(group_module.TorchDistributedGroup, "broadcast_module", lambda self, module: None)
    monkeypatch.setattr(group_module.TorchDistributedGroup, "max", lambda self, array: array)  # the ranks agree


def test_a_model_with_the_automatic_batch_size_loads_on_any_world_size(tmp_path, monkeypatch):
    """batch_size=None saved as the value it chose (64 on one process): learn() works it out again for a group of 3."""
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_gr2po.distributed import DistributedGR2PO

    GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=4), n_steps=16).save(tmp_path / "automatic.zip")
    GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=4), n_steps=16, batch_size=64).save(tmp_path / "chosen.zip")
    pretend_to_be_a_rank(monkeypatch, 0, 3)
    model = DistributedGR2PO.load(tmp_path / "automatic.zip", env=make_vec_env("Pendulum-v1", n_envs=4))
    assert model.group.world_size == 3 and model.batch_size == model._adaptive_batch_size == 64  # learn() recomputes it
    assert model._group_default_batch_size() == 3 * 64  # what learn() takes: each rank's share of the group's minibatch
    with pytest.raises(ValueError, match=r"must be a multiple of the world size 3 .* got 64"):
        DistributedGR2PO.load(tmp_path / "chosen.zip", env=make_vec_env("Pendulum-v1", n_envs=4))


def test_the_group_s_envs_get_one_process_s_seeds_and_hyperparams_name_nn(monkeypatch):
    """Rank r seeds its n envs seed + n r + i: the group's envs are seed + 0, 1, 2, ... (a stride of 1,000 overlapped)."""
    import argparse

    from torch import nn

    import sb3_gr2po.distributed.group as group_module
    from sb3_gr2po.distributed.__main__ import _make_model, parse_hyperparameters

    pretend_to_be_a_rank(monkeypatch, 1, 2)
    hyperparams = ["n_steps=8", "policy_kwargs=dict(net_arch=[8], activation_fn=nn.ReLU)"]
    args = argparse.Namespace(env="Pendulum-v1", n_envs=1500, seed=7, envpool=False, resume=None, normalize=False,
                              hyperparams=hyperparams)  # fmt: skip
    model = _make_model(args, group_module.TorchDistributedGroup())
    assert model.seed == 7 + 1500 and model.env.unwrapped._seeds[:2] == [1507, 1508]  # rank 0 holds 7 .. 1506
    assert model.policy_kwargs["activation_fn"] is nn.ReLU and model.policy_kwargs["net_arch"] == [8]
    with pytest.raises(SystemExit, match=r"--hyperparams seed: set by the command \(--seed\)"):
        parse_hyperparameters(["seed=3"])
    with pytest.raises(SystemExit, match=r"--hyperparams policy_kwargs: name 'th' is not defined \(known: \["):
        parse_hyperparameters(["policy_kwargs=dict(activation_fn=th.nn.ReLU)"])


def test_state_baseline_is_refused_across_processes_before_any_group_is_needed():
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_gr2po.distributed import DistributedGR2PO

    with pytest.raises(ValueError, match="state_baseline=True is not supported across processes"):
        DistributedGR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), state_baseline=True)
