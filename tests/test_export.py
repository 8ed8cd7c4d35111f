"""ONNX export: parity with predict for every action space, normalisation folded in, the CLI."""

import ast
import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch as th
from envs import ShapedBoxEnv
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import (
    IdentityEnv,
    IdentityEnvBox,
    IdentityEnvMultiBinary,
    IdentityEnvMultiDiscrete,
    SimpleMultiObsEnv,
)
from stable_baselines3.common.vec_env import VecNormalize

from sb3_gr2po import GR2PO, __version__, export_onnx
from sb3_gr2po.common import version as version_module
from sb3_gr2po.export import ExportError, find_zoo_run, ort_session, sample_observations, verify
from sb3_gr2po.export.__main__ import main as export_cli

SMALL = dict(n_steps=16, batch_size=32, n_epochs=2, seed=0)


def trained(env, policy="MlpPolicy", **kwargs):
    model = GR2PO(policy, env, **SMALL, **kwargs)
    model.learn(64)
    return model


def onnx_actions(path, observations):
    session = ort_session(path)
    feeds = observations if isinstance(observations, dict) else {"observation": observations}
    return session.run(None, feeds)[0]


def assert_parity(model, path, vec_normalize=None, n=37, atol=1e-5):
    rng = np.random.default_rng(1)
    raw = sample_observations(model.observation_space, n, rng, far=100.0)
    normalized = vec_normalize.normalize_obs(raw) if vec_normalize is not None else raw
    expected, _ = model.predict(normalized, deterministic=True)
    actual = onnx_actions(path, raw)
    assert actual.shape == expected.shape and actual.dtype == expected.dtype
    np.testing.assert_allclose(actual, expected, atol=atol, rtol=0)


@pytest.mark.parametrize(
    "env_fn",
    [
        lambda: IdentityEnvBox(ep_length=10),
        lambda: IdentityEnv(4, ep_length=10),
        lambda: IdentityEnvMultiDiscrete(3, ep_length=10),
        lambda: IdentityEnvMultiBinary(3, ep_length=10),
        ShapedBoxEnv,
    ],
    ids=["Box", "Discrete", "MultiDiscrete", "MultiBinary", "ShapedBox"],
)
def test_parity_every_action_space(tmp_path, env_fn):
    model = trained(make_vec_env(env_fn, n_envs=2, seed=0))
    path = export_onnx(model, tmp_path / "actor.onnx")
    assert_parity(model, path)


def test_parity_with_vec_normalize_beyond_clip_and_batch_sizes(tmp_path):
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0), clip_obs=2.0)
    model = trained(env)
    env.obs_rms.mean = np.array([0.3, -0.2, 1.0])  # non-trivial statistics
    env.obs_rms.var = np.array([0.5, 2.0, 9.0])
    path = export_onnx(model, tmp_path / "actor.onnx", vec_normalize=env)
    raw = np.array([[100.0, -100.0, 50.0], [0.1, 0.2, 0.3]], np.float32)  # first row far beyond clip_obs
    assert np.abs(env.normalize_obs(raw)[0]).max() == 2.0
    expected, _ = model.predict(env.normalize_obs(raw), deterministic=True)
    np.testing.assert_allclose(onnx_actions(path, raw), expected, atol=1e-5)
    for batch in (1, 37):
        assert_parity(model, path, env, n=batch)


def test_verification_reaches_the_clip_whatever_the_statistics_scale(tmp_path, monkeypatch):
    """Observations with a std of 100: values 100 raw units out normalise to 1, far inside clip_obs (10)."""
    import sb3_gr2po.export.verification as verification
    from sb3_gr2po.export import in_raw_units, verify

    env = VecNormalize(make_vec_env("InvertedPendulum-v5", n_envs=2, seed=0))  # an unbounded Box
    model = trained(env)
    env.obs_rms.mean, env.obs_rms.var = np.array([5.0, -5.0, 0.0, 50.0]), np.full(4, 1e4)
    raw = in_raw_units(sample_observations(model.observation_space, 256, np.random.default_rng(0), far=100.0),
                       model.observation_space, env)  # fmt: skip
    clipped = np.abs(env.normalize_obs(raw)) == env.clip_obs
    assert 0.3 < clipped.mean() < 0.7  # about half the entries land on the clip
    fed = []
    monkeypatch.setattr(verification, "in_raw_units", lambda *args: fed.append(in_raw_units(*args)) or fed[-1])
    assert verify(model, export_onnx(model, tmp_path / "actor.onnx", vec_normalize=env), env) < 1e-5
    assert 0.3 < (np.abs(env.normalize_obs(fed[0])) == env.clip_obs).mean() < 0.7  # what verify fed the graph
    # the actor's own normaliser (normalize_observations, no VecNormalize): its statistics, its clip
    own = trained(make_vec_env("InvertedPendulum-v5", n_envs=2, seed=0))
    normalizer = own.policy.features_extractor.normalizer
    normalizer.mean.fill_(3.0), normalizer.var.fill_(1e4)  # what forward reads (inference-mode batch norm)
    assert verify(own, export_onnx(own, tmp_path / "own.onnx"), None) < 1e-5
    with th.no_grad():
        normalized = normalizer(th.as_tensor(fed[-1]))
    assert 0.3 < (normalized.abs() == normalizer.clip_obs).float().mean() < 0.7


def test_squashed_gsde_unscales_like_predict(tmp_path):
    model = trained("Pendulum-v1", n_envs=2, use_sde=True, policy_kwargs=dict(squash_output=True))
    assert_parity(model, export_onnx(model, tmp_path / "actor.onnx"))


def test_dict_observations_named_inputs(tmp_path):
    env = VecNormalize(make_vec_env(lambda: SimpleMultiObsEnv(random_start=True), n_envs=2, seed=0), norm_obs_keys=["vec"])
    model = trained(env, "MultiInputPolicy")
    path = export_onnx(model, tmp_path / "actor.onnx", vec_normalize=env)
    assert [i.name for i in onnx.load(str(path)).graph.input] == list(model.observation_space.spaces)
    assert_parity(model, path, env)


def test_image_observations(tmp_path, capsys):
    from test_spaces import TinyImageEnv

    model = trained(
        make_vec_env(TinyImageEnv, n_envs=2, seed=0),
        "CnnPolicy",
        policy_kwargs=dict(features_extractor_kwargs=dict(features_dim=16)),
    )
    assert_parity(model, export_onnx(model, tmp_path / "actor.onnx"), n=5)
    # trained on a channel-last env (SB3's VecTransposeImage): the camera's (H, W, C) with channels_last
    assert model.observation_space.shape == (1, 36, 36)
    path = export_onnx(model, tmp_path / "camera.onnx", channels_last=True)
    frames = np.random.default_rng(0).integers(0, 256, (5, 36, 36, 1)).astype(np.float32)
    expected, _ = model.predict(frames.astype(np.uint8), deterministic=True)  # predict takes them too (it transposes)
    np.testing.assert_array_equal(onnx_actions(path, frames), expected)
    metadata = {prop.key: prop.value for prop in onnx.load(str(path)).metadata_props}
    assert json.loads(metadata["input_shapes"]) == {"observation": ["batch", 36, 36, 1]}
    assert verify(model, path, None, n=5, channels_last=True) == 0.0
    pendulum = trained(make_vec_env("Pendulum-v1", n_envs=2))
    with pytest.raises(ValueError, match="has no channel-first image input"):
        export_onnx(pendulum, tmp_path / "x.onnx", channels_last=True)
    model.save(tmp_path / "camera.zip")
    assert export_cli([str(tmp_path / "camera.zip"), "--channels-last", "--n-verify", "5"]) == 0
    assert "max |diff| vs predict = 0" in capsys.readouterr().out
    pendulum.save(tmp_path / "pendulum.zip")
    assert export_cli([str(tmp_path / "pendulum.zip"), "--channels-last"]) == 2
    assert "--channels-last: " in capsys.readouterr().err


def test_metadata(tmp_path):
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0))
    model = trained(env)
    meta = {p.key: p.value for p in onnx.load(str(export_onnx(model, tmp_path / "a.onnx", env))).metadata_props}
    assert meta["sb3_gr2po_version"] == __version__
    assert meta["observation_space"].startswith("Box(") and meta["action_space"].startswith("Box(")
    assert json.loads(meta["normalization"])["obs_normalization"] == "VecNormalize"


def test_version_from_metadata_or_version_txt(monkeypatch):
    version_txt = (Path(version_module.__file__).parents[1] / "version.txt").read_text().strip()
    assert __version__ == version_module.package_version()

    def no_metadata(name):
        raise version_module.PackageNotFoundError(name)

    monkeypatch.setattr(version_module, "version", no_metadata)
    version_module.package_version.cache_clear()
    try:
        assert version_module.package_version() == version_txt  # a source tree with no distribution metadata
    finally:
        version_module.package_version.cache_clear()


def test_export_package_imports_neither_the_root_nor_the_cli():
    package = Path(version_module.__file__).parents[1]
    for module in [*package.rglob("*.py"), *(package.parent / "zoo_plugins").rglob("*.py")]:
        in_export = module.parent == package / "export"
        for node in ast.walk(ast.parse(module.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom):
                names.append("sb3_gr2po" if in_export and node.level >= 2 else (node.module or ""))
            if in_export:
                assert "sb3_gr2po" not in names, f"{module} imports the package root"
            if module != package / "export" / "__main__.py":
                assert "sb3_gr2po.export.__main__" not in names, f"{module} imports the export CLI"
    # no import cycle: the library modules import on their own, in a fresh interpreter
    code = "import sb3_gr2po.export.verification, sb3_gr2po.export.loading, sb3_gr2po.export.onnx_export, sb3_gr2po"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)


def test_mismatched_vec_normalize_is_refused(tmp_path):
    model = trained("Pendulum-v1", n_envs=2)
    other = VecNormalize(make_vec_env("CartPole-v1", n_envs=2))
    with pytest.raises(ValueError, match=r"shape \(4,\) do not match the model's observation shape \(3,\)"):
        export_onnx(model, tmp_path / "a.onnx", vec_normalize=other)


def zoo_layout(tmp_path, env_id="Pendulum-v1", exp_id=2):
    """A run folder as `python -m rl_zoo3.train --algo gr2po` leaves it."""
    env = VecNormalize(make_vec_env(env_id, n_envs=2, seed=0))
    model = trained(env)
    run = tmp_path / "logs" / "gr2po" / f"{env_id}_{exp_id}"
    (run / env_id).mkdir(parents=True)
    model.save(run / f"{env_id}.zip")
    env.save(run / env_id / "vecnormalize.pkl")
    return run


def test_cli_from_zoo_folder_and_model_zip(tmp_path, capsys):
    zoo_layout(tmp_path, exp_id=1)
    run = zoo_layout(tmp_path, exp_id=2)
    out = tmp_path / "pendulum.onnx"
    assert export_cli(["--algo", "gr2po", "--env", "Pendulum-v1", "-f", str(tmp_path / "logs"), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Pendulum-v1_2" in printed and "vecnormalize.pkl" in printed and "verified" in printed
    assert out.exists()
    model_zip = run / "Pendulum-v1.zip"
    assert export_cli([str(model_zip), "--vecnormalize", str(run / "Pendulum-v1" / "vecnormalize.pkl")]) == 0
    assert model_zip.with_suffix(".onnx").exists()


def hand_made_zoo_folder(root):
    """Empty files where the zoo's train (``--save-freq``, evaluations) and GR2PO's registration write them."""
    files = [
        "gr2po/Pendulum-v1_1/rl_model_50_steps.zip",  # a run without VecNormalize
        "gr2po/Pendulum-v1_3/Pendulum-v1.zip",
        "gr2po/Pendulum-v1_3/best_model.zip",
        "gr2po/Pendulum-v1_3/best_model_vecnormalize.pkl",  # GR2PO's registration saves it at each new best
        "gr2po/Pendulum-v1_3/Pendulum-v1/vecnormalize.pkl",
        "gr2po/Pendulum-v1_3/rl_model_100_steps.zip",
        "gr2po/Pendulum-v1_3/rl_model_vecnormalize_100_steps.pkl",
        "gr2po/Pendulum-v1_3/rl_model_200_steps.zip",  # its statistics are missing
        "gr2po/Pendulum-v1_3/rl_model_1000_steps.zip",  # the last: 1000 > 200 although "1000" < "200"
        "gr2po/Pendulum-v1_3/rl_model_vecnormalize_1000_steps.pkl",
        "gr2po/Pendulum-v1_extra/Pendulum-v1.zip",  # not a run id
        "gr2po/Pendulum-v10_9/Pendulum-v10.zip",  # another env
        "gr2po/Pendulum-v1.zip",  # --exp-id -1
        "ppo/ALE-Pong-v5_2/ALE-Pong-v5.zip",  # the zoo's folder name for ALE/Pong-v5
        "ppo/ALE-Pong-v5_2/ALE-Pong-v5/vecnormalize.pkl",
    ]
    for name in files:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).touch()
    return root / "gr2po" / "Pendulum-v1_3"


def test_find_zoo_run_final_best_and_checkpoints(tmp_path):
    logs = tmp_path / "logs"
    run = hand_made_zoo_folder(logs)
    stats = run / "Pendulum-v1" / "vecnormalize.pkl"
    assert find_zoo_run(logs, "gr2po", "Pendulum-v1") == (run / "Pendulum-v1.zip", stats)
    assert find_zoo_run(str(logs), "gr2po", "Pendulum-v1", exp_id=3) == (run / "Pendulum-v1.zip", stats)
    assert find_zoo_run(logs, "gr2po", "Pendulum-v1", load_best=True) == (
        run / "best_model.zip",
        run / "best_model_vecnormalize.pkl",
    )
    assert find_zoo_run(logs, "gr2po", "Pendulum-v1", load_checkpoint=100) == (
        run / "rl_model_100_steps.zip",
        run / "rl_model_vecnormalize_100_steps.pkl",
    )
    assert find_zoo_run(logs, "gr2po", "Pendulum-v1", load_last_checkpoint=True) == (
        run / "rl_model_1000_steps.zip",
        run / "rl_model_vecnormalize_1000_steps.pkl",
    )
    first = logs / "gr2po" / "Pendulum-v1_1"
    assert find_zoo_run(logs, "gr2po", "Pendulum-v1", exp_id=1, load_last_checkpoint=True) == (
        first / "rl_model_50_steps.zip",
        None,
    )
    assert find_zoo_run(logs, "gr2po", "Pendulum-v1", exp_id=-1) == (logs / "gr2po" / "Pendulum-v1.zip", None)
    assert find_zoo_run(logs, "ppo", "ALE/Pong-v5") == (
        logs / "ppo" / "ALE-Pong-v5_2" / "ALE-Pong-v5.zip",
        logs / "ppo" / "ALE-Pong-v5_2" / "ALE-Pong-v5" / "vecnormalize.pkl",
    )


def test_a_best_model_without_its_own_statistics_takes_the_run_s_only_while_the_run_is_unfinished(tmp_path):
    """The zoo writes vecnormalize.pkl at each new best, then at the end: a finished run's are not the best's."""
    logs = tmp_path / "logs"
    run = hand_made_zoo_folder(logs)
    (run / "best_model_vecnormalize.pkl").unlink()  # a run made before GR2PO's registration saved them
    with pytest.raises(ExportError, match="holds the statistics of the end of the run, not of its best evaluation"):
        find_zoo_run(logs, "gr2po", "Pendulum-v1", load_best=True)
    (run / "Pendulum-v1.zip").unlink()  # killed before its end: vecnormalize.pkl is the last best's
    assert find_zoo_run(logs, "gr2po", "Pendulum-v1", load_best=True) == (
        run / "best_model.zip",
        run / "Pendulum-v1" / "vecnormalize.pkl",
    )


def test_find_zoo_run_refusals(tmp_path, monkeypatch):
    logs = tmp_path / "logs"
    run = hand_made_zoo_folder(logs)
    with pytest.raises(ExportError, match=r"rl_model_200_steps.zip has no rl_model_vecnormalize_200_steps.pkl beside it"):
        find_zoo_run(logs, "gr2po", "Pendulum-v1", load_checkpoint=200)
    with pytest.raises(ExportError, match=r"No model found for gr2po on Pendulum-v1.*rl_model_300_steps.zip"):
        find_zoo_run(logs, "gr2po", "Pendulum-v1", load_checkpoint=300)
    (logs / "gr2po" / "Pendulum-v1_1" / "rl_model_50_steps.zip").unlink()
    with pytest.raises(ExportError, match="No checkpoint found for gr2po on Pendulum-v1"):
        find_zoo_run(logs, "gr2po", "Pendulum-v1", exp_id=1, load_last_checkpoint=True)
    with pytest.raises(ExportError, match=r"Pendulum-v1_7 folder was not found"):
        find_zoo_run(logs, "gr2po", "Pendulum-v1", exp_id=7)
    with pytest.raises(ExportError, match="no run of gr2po on CartPole-v1 under"):
        find_zoo_run(logs, "gr2po", "CartPole-v1")
    with pytest.raises(ExportError, match="choose one of --load-best, --load-checkpoint and --load-last-checkpoint"):
        find_zoo_run(logs, "gr2po", "Pendulum-v1", load_best=True, load_last_checkpoint=True)
    assert (run / "best_model.zip").is_file()
    monkeypatch.setitem(sys.modules, "rl_zoo3.utils", None)  # the zoo not installed
    with pytest.raises(ExportError, match=r'finding an RL Zoo run needs rl_zoo3 .*pip install "sb3-gr2po\[zoo\]"'):
        find_zoo_run(logs, "gr2po", "Pendulum-v1")


def test_cli_zoo_checkpoints_with_their_statistics(tmp_path, capsys):
    run = zoo_layout(tmp_path)
    model = GR2PO.load(run / "Pendulum-v1.zip")
    model.save(run / "rl_model_64_steps.zip")
    model.save(run / "rl_model_32_steps.zip")  # saved without statistics of its own
    checkpoint_stats = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2))  # not the run's final statistics
    checkpoint_stats.obs_rms.mean = np.array([0.5, -0.5, 2.0])
    checkpoint_stats.obs_rms.var = np.array([0.3, 0.4, 4.0])
    checkpoint_stats.save(run / "rl_model_vecnormalize_64_steps.pkl")
    logs = str(tmp_path / "logs")
    out = tmp_path / "checkpoint.onnx"
    assert export_cli(["--env", "Pendulum-v1", "-f", logs, "--load-checkpoint", "64", "-o", str(out)]) == 0
    assert f"from {run / 'rl_model_64_steps.zip'} with {run / 'rl_model_vecnormalize_64_steps.pkl'}" in capsys.readouterr().out
    assert_parity(model, out, checkpoint_stats)
    assert export_cli(["--env", "Pendulum-v1", "-f", logs, "--load-last-checkpoint", "-o", str(out)]) == 0
    assert "rl_model_64_steps.zip with" in capsys.readouterr().out
    assert export_cli(["--env", "Pendulum-v1", "-f", logs, "--load-checkpoint", "32", "-o", str(out)]) == 2
    assert "give --vecnormalize to use them anyway" in capsys.readouterr().err
    final_stats = run / "Pendulum-v1" / "vecnormalize.pkl"
    command = ["--env", "Pendulum-v1", "-f", logs, "--load-checkpoint", "32", "--vecnormalize", str(final_stats)]
    assert export_cli([*command, "-o", str(out)]) == 0
    assert f"from {run / 'rl_model_32_steps.zip'} with {final_stats}" in capsys.readouterr().out
    declined = ["--env", "Pendulum-v1", "-f", logs, "--load-checkpoint", "32", "--no-vecnormalize", "-o", str(out)]
    assert export_cli(declined) == 0 and "(no observation normalisation)" in capsys.readouterr().out  # declined: not refused
    for bad, message in (
        (["--n-verify", "0"], "--n-verify must be at least 1"),
        (["--atol", "nan"], "--atol must be a finite"),
    ):
        with pytest.raises(SystemExit):
            export_cli([str(run / "Pendulum-v1.zip"), "--no-vecnormalize", *bad])
        assert message in capsys.readouterr().err
    with pytest.raises(SystemExit):
        export_cli(["--env", "Pendulum-v1", "-f", logs, "--load-best", "--load-last-checkpoint"])
    with pytest.raises(SystemExit):
        export_cli([str(run / "Pendulum-v1.zip"), "--load-checkpoint", "64"])  # a zoo choice without --env


def test_cli_without_onnx_installed_exits_2_naming_the_extra(tmp_path, capsys, monkeypatch):
    import importlib

    import sb3_gr2po.export.onnx_export as onnx_export

    import_module = importlib.import_module

    def without_onnxruntime(name, *args, **kwargs):
        if name == "onnxruntime":
            raise ImportError("No module named 'onnxruntime'")
        return import_module(name, *args, **kwargs)

    monkeypatch.setattr(onnx_export.importlib, "import_module", without_onnxruntime)  # what _require imports with
    run = zoo_layout(tmp_path)
    assert export_cli([str(run / "Pendulum-v1.zip"), "--no-vecnormalize"]) == 2  # 1 is kept for a mismatch
    assert capsys.readouterr().err == 'error: onnxruntime is needed for the ONNX export: pip install "sb3-gr2po[onnx]"\n'
    assert not list(run.glob("*.onnx*"))  # nothing left behind


def test_cli_corrupt_and_mismatched_stats(tmp_path, capsys):
    run = zoo_layout(tmp_path)
    model_zip = run / "Pendulum-v1.zip"
    corrupt = tmp_path / "corrupt.pkl"
    corrupt.write_bytes(b"not a pickle")
    assert export_cli([str(model_zip), "--vecnormalize", str(corrupt)]) == 2
    assert "not a readable vecnormalize.pkl" in capsys.readouterr().err
    wrong_type = tmp_path / "dict.pkl"
    wrong_type.write_bytes(pickle.dumps({"mean": 0}))
    assert export_cli([str(model_zip), "--vecnormalize", str(wrong_type)]) == 2
    assert "not VecNormalize statistics" in capsys.readouterr().err
    mismatched = tmp_path / "cartpole.pkl"
    VecNormalize(make_vec_env("CartPole-v1", n_envs=2)).save(mismatched)
    assert export_cli([str(model_zip), "--vecnormalize", str(mismatched)]) == 2
    assert "do not match" in capsys.readouterr().err
    assert export_cli(["--env", "Hopper-v5", "-f", str(tmp_path / "logs")]) == 2
    assert "no run of gr2po on Hopper-v5" in capsys.readouterr().err


def test_latency_runs(tmp_path):
    from sb3_gr2po.benchmark.latency import main as bench

    bench(["--envs", "Hopper", "--net-arch", "8,8", "--blocks", "2", "--calls", "20", "--out", str(tmp_path / "t.md")])
    table = (tmp_path / "t.md").read_text()
    assert "| Hopper | 8x8 |" in table and "onnxruntime" in table


def test_a_model_file_with_statistics_beside_it_is_not_exported_without_them_by_default(tmp_path, capsys):
    """Exported alone, an actor trained under VecNormalize would get raw observations, and its verification (against
    predict on raw ones) would pass: the statistics beside it must be taken or declined by name."""
    run = zoo_layout(tmp_path)
    model_zip, stats = run / "Pendulum-v1.zip", run / "Pendulum-v1" / "vecnormalize.pkl"
    assert export_cli([str(model_zip)]) == 2
    error = capsys.readouterr().err
    assert f"{stats} beside {model_zip}" in error and f"give --vecnormalize {stats}" in error
    assert not model_zip.with_suffix(".onnx").exists()
    assert export_cli([str(model_zip), "--no-vecnormalize"]) == 0
    assert "(no observation normalisation)" in capsys.readouterr().out
    assert export_cli([str(model_zip), "--vecnormalize", str(stats)]) == 0
    assert f"with {stats}" in capsys.readouterr().out
