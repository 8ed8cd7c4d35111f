"""
Export a GR2PO model to ONNX and verify the file against ``predict`` with onnxruntime.

From a model file (optionally with the VecNormalize statistics it was trained under):

    python -m sb3_gr2po.export model.zip --vecnormalize vecnormalize.pkl -o actor.onnx

From an RL Zoo log folder (latest run unless --exp-id; its vecnormalize.pkl is found by itself):

    python -m sb3_gr2po.export --algo gr2po --env Hopper-v5 -f logs/ -o hopper.onnx

The exit status is non-zero when onnxruntime and ``predict`` disagree by more than --atol.
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from sb3_gr2po.export.onnx_export import check_vec_normalize, export_onnx, observation_input_names, ort_session


class ExportError(RuntimeError):
    """A model, statistics file or run folder that cannot be exported as asked."""


def algorithm_class(name: str) -> type[BaseAlgorithm]:
    """
    :param name: ``gr2po``, or an on-policy SB3/sb3-contrib algorithm name (``ppo``, ``a2c``, ``trpo``)
    :return: its class
    """
    from stable_baselines3 import A2C, PPO

    from sb3_gr2po import GR2PO

    classes: dict[str, type[BaseAlgorithm]] = {"gr2po": GR2PO, "ppo": PPO, "a2c": A2C}
    try:
        from sb3_contrib import TRPO

        classes["trpo"] = TRPO
    except ImportError:
        pass
    if name.lower() not in classes:
        raise ExportError(f"--algo must be one of {sorted(classes)} (an actor with a deterministic head), got {name!r}")
    return classes[name.lower()]


def load_vec_normalize(path: str | Path) -> VecNormalize:
    """
    Unpickle VecNormalize statistics without an env (only the statistics are needed).

    :param path: a ``vecnormalize.pkl`` written by ``VecNormalize.save``
    :return: the VecNormalize object (its ``venv`` is unset)
    :raises ExportError: when the file is missing, corrupt or not VecNormalize statistics
    """
    path = Path(path)
    if not path.is_file():
        raise ExportError(f"vecnormalize file not found: {path}")
    try:
        with path.open("rb") as handle:
            stats = pickle.load(handle)
    except Exception as error:
        raise ExportError(f"{path} is not a readable vecnormalize.pkl ({type(error).__name__}: {error})") from error
    if not isinstance(stats, VecNormalize):
        raise ExportError(f"{path} holds a {type(stats).__name__}, not VecNormalize statistics")
    return stats


def find_zoo_run(folder: str, algo: str, env_id: str, exp_id: int = 0, load_best: bool = False) -> tuple[Path, Path | None]:
    """
    The model and statistics of an RL Zoo run: ``{folder}/{algo}/{env}_{id}/{env}.zip`` and
    ``{folder}/{algo}/{env}_{id}/{env}/vecnormalize.pkl`` (the latest id when ``exp_id`` is 0).

    :param folder: the zoo's log folder (``-f``)
    :param algo: algorithm name, e.g. ``gr2po``
    :param env_id: env id, e.g. ``Hopper-v5``
    :param exp_id: run id; 0 for the latest
    :param load_best: take ``best_model.zip`` (written by the zoo's evaluation callback)
    :return: the model path and the statistics path (``None`` when the run used no VecNormalize)
    """
    algo_folder = Path(folder) / algo
    if exp_id == 0:
        ids = [int(p.name.rsplit("_", 1)[1]) for p in algo_folder.glob(f"{env_id}_*") if p.name.rsplit("_", 1)[1].isdigit()]
        if not ids:
            raise ExportError(f"no run of {algo} on {env_id} under {algo_folder}")
        exp_id = max(ids)
    run = algo_folder / f"{env_id}_{exp_id}"
    model_path = run / ("best_model.zip" if load_best else f"{env_id}.zip")
    if not model_path.is_file():
        raise ExportError(f"model not found: {model_path}")
    stats_path = run / env_id / "vecnormalize.pkl"
    return model_path, stats_path if stats_path.is_file() else None


def sample_observations(observation_space: spaces.Space, n: int, rng: np.random.Generator, far: float) -> Any:
    """
    Observations to verify with: the space's own samples, and for unbounded Box spaces also values
    ``far`` times beyond the normalisation clip (to exercise the clipping folded into the graph).
    """
    if isinstance(observation_space, spaces.Dict):
        return {key: sample_observations(space, n, rng, far) for key, space in observation_space.spaces.items()}
    observation_space.seed(int(rng.integers(2**31)))
    samples = np.stack([observation_space.sample() for _ in range(n)]).astype(np.float32)
    if isinstance(observation_space, spaces.Box) and np.issubdtype(observation_space.dtype, np.floating):
        unbounded = ~(np.isfinite(observation_space.low) & np.isfinite(observation_space.high))
        scale = rng.choice([1.0, far], size=samples.shape).astype(np.float32)
        samples = np.where(unbounded, samples * scale, samples).astype(np.float32)
    return samples


def verify(model: BaseAlgorithm, onnx_path: Path, vec_normalize: VecNormalize | None, n: int = 256, seed: int = 0) -> float:
    """
    :return: the largest absolute difference between onnxruntime on raw observations and
        ``model.predict(vec_normalize.normalize_obs(obs), deterministic=True)``
    """
    rng = np.random.default_rng(seed)
    clip = vec_normalize.clip_obs if vec_normalize is not None else 10.0
    raw = sample_observations(model.observation_space, n, rng, far=10.0 * clip)
    normalized = vec_normalize.normalize_obs(raw) if vec_normalize is not None else raw
    expected, _ = model.predict(normalized, deterministic=True)
    session = ort_session(onnx_path)
    names = observation_input_names(model.observation_space)
    feeds = {name: raw[name] for name in names} if isinstance(raw, dict) else {names[0]: raw}
    (actual,) = session.run(None, feeds)
    if actual.shape != np.shape(expected):
        raise ExportError(f"onnx action shape {actual.shape} != predict's {np.shape(expected)}")
    return float(np.max(np.abs(actual.astype(np.float64) - np.asarray(expected, dtype=np.float64))))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_gr2po.export", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("model", nargs="?", help="model .zip (or use --algo/--env/-f)")
    parser.add_argument("--vecnormalize", help="vecnormalize.pkl the model was trained under")
    parser.add_argument("--algo", default="gr2po", help="zoo algorithm folder (with --env)")
    parser.add_argument("--env", help="zoo env id: find the run under -f/--folder")
    parser.add_argument("-f", "--folder", default="logs", help="zoo log folder")
    parser.add_argument("--exp-id", type=int, default=0, help="zoo run id (0: latest)")
    parser.add_argument("--load-best", action="store_true", help="export the zoo run's best_model.zip")
    parser.add_argument("-o", "--output", help="output .onnx (default: next to the model)")
    parser.add_argument("--opset", type=int, default=17)
    parser.add_argument("--atol", type=float, default=1e-5, help="largest allowed onnxruntime/predict difference")
    parser.add_argument("--n-verify", type=int, default=256, help="observations to verify with")
    args = parser.parse_args(argv)

    try:
        if args.env:
            model_path, stats_path = find_zoo_run(args.folder, args.algo, args.env, args.exp_id, args.load_best)
            if args.vecnormalize:
                stats_path = Path(args.vecnormalize)
        elif args.model:
            model_path, stats_path = Path(args.model), Path(args.vecnormalize) if args.vecnormalize else None
        else:
            parser.error("give a model .zip, or --env (with -f) for an RL Zoo run")
        if not model_path.is_file():
            raise ExportError(f"model not found: {model_path}")
        try:
            model = algorithm_class(args.algo).load(model_path, device="cpu")
        except (zipfile.BadZipFile, EOFError, KeyError, ValueError) as error:
            raise ExportError(f"{model_path} is not a readable {args.algo} model ({type(error).__name__}: {error})") from error
        vec_normalize = load_vec_normalize(stats_path) if stats_path is not None else None
        if vec_normalize is not None:
            try:
                check_vec_normalize(vec_normalize, model.observation_space)
            except ValueError as error:
                raise ExportError(f"{stats_path}: {error}") from error
        output = Path(args.output) if args.output else model_path.with_suffix(".onnx")
        if not output.parent.is_dir() or not os.access(output.parent, os.W_OK):
            raise ExportError(f"cannot write {output}: {output.parent} is not a writable folder")
        # Written beside the output and moved into place only once verified: a failed export leaves
        # no .onnx behind (and an earlier good one untouched).
        fd, tmp_name = tempfile.mkstemp(dir=output.parent, prefix=f".{output.stem}.", suffix=".onnx")
        os.close(fd)
        tmp = Path(tmp_name)
        try:
            export_onnx(model, tmp, vec_normalize, opset=args.opset)
            max_difference = verify(model, tmp, vec_normalize, n=args.n_verify)
            if max_difference > args.atol:
                print(
                    f"MISMATCH: onnxruntime vs predict max |diff| = {max_difference:.3g} > atol {args.atol:g}; "
                    f"{output} was not written",
                    file=sys.stderr,
                )
                return 1
            os.replace(tmp, output)
        finally:
            tmp.unlink(missing_ok=True)
    except (ExportError, OSError) as failure:
        print(f"error: {failure}", file=sys.stderr)
        return 2
    normalization = f" with {stats_path}" if vec_normalize is not None else " (no observation normalisation)"
    print(f"wrote {output} from {model_path}{normalization}")
    print(f"verified with onnxruntime on {args.n_verify} observations: max |diff| vs predict = {max_difference:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
