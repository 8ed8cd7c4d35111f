"""
Export a GR2PO model to ONNX and verify the file against ``predict`` with onnxruntime.

From a model file (optionally with the VecNormalize statistics it was trained under; statistics found beside the
file must be named with --vecnormalize, or declined with --no-vecnormalize):

    python -m sb3_gr2po.export model.zip --vecnormalize vecnormalize.pkl -o actor.onnx

From an RL Zoo log folder, the model chosen as the zoo's enjoy chooses it (latest run unless
--exp-id; final model unless --load-best, --load-checkpoint N or --load-last-checkpoint) and the
VecNormalize statistics saved with that model found by themselves:

    python -m sb3_gr2po.export --algo gr2po --env Hopper-v5 -f logs/ -o hopper.onnx
    python -m sb3_gr2po.export --algo gr2po --env Hopper-v5 -f logs/ --load-checkpoint 150000

The exit status is non-zero when onnxruntime and ``predict`` disagree by more than --atol.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from sb3_gr2po.common.files import new_temporary_file
from sb3_gr2po.export.loading import (
    ExportError,
    find_zoo_model,
    load_model,
    load_vec_normalize,
    vec_normalize_beside,
    zoo_vec_normalize_path,
)
from sb3_gr2po.export.onnx_export import channels_first_images, check_vec_normalize, export_onnx
from sb3_gr2po.export.verification import verify


def main(argv: list[str] | None = None) -> int:
    """
    :param argv: the command-line arguments (``sys.argv[1:]`` when ``None``)
    :return: the exit status: 0 written and verified, 1 onnxruntime and ``predict`` disagree, 2 refused
    """
    parser = argparse.ArgumentParser(
        prog="python -m sb3_gr2po.export", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("model", nargs="?", help="model .zip (or use --algo/--env/-f)")
    statistics = parser.add_mutually_exclusive_group()
    statistics.add_argument("--vecnormalize", help="vecnormalize.pkl the model was trained under")
    statistics.add_argument(
        "--no-vecnormalize", action="store_true", help="export without the VecNormalize statistics found beside the model"
    )
    parser.add_argument("--algo", default="gr2po", help="zoo algorithm folder (with --env)")
    parser.add_argument("--env", help="zoo env id: find the run under -f/--folder")
    parser.add_argument("-f", "--folder", default="logs", help="zoo log folder")
    parser.add_argument("--exp-id", type=int, default=0, help="zoo run id (0: latest; -1: the model right in FOLDER/ALGO)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--load-best", action="store_true", help="export the zoo run's best_model.zip")
    which.add_argument(
        "--load-checkpoint", type=int, metavar="N", help="export the zoo run's checkpoint after N timesteps (--save-freq)"
    )
    which.add_argument("--load-last-checkpoint", action="store_true", help="export the zoo run's latest checkpoint")
    parser.add_argument("-o", "--output", help="output .onnx (default: next to the model)")
    parser.add_argument("--opset", type=int, default=17)
    parser.add_argument(
        "--channels-last",
        action="store_true",
        help="image models: take images (H, W, C), as a camera gives them (SB3 trains channel-first)",
    )
    parser.add_argument("--atol", type=float, default=1e-5, help="largest allowed onnxruntime/predict difference")
    parser.add_argument("--n-verify", type=int, default=256, help="observations to verify with")
    args = parser.parse_args(argv)
    if args.n_verify < 1:
        parser.error(f"--n-verify must be at least 1 (observations to verify with), got {args.n_verify}")
    if not math.isfinite(args.atol) or args.atol < 0:
        parser.error(f"--atol must be a finite number >= 0, got {args.atol}")
    if not args.env and (args.load_best or args.load_checkpoint is not None or args.load_last_checkpoint):
        parser.error("--load-best, --load-checkpoint and --load-last-checkpoint choose a model of a zoo run: give --env")

    try:
        if args.env:
            model_path = find_zoo_model(
                args.folder,
                args.algo,
                args.env,
                exp_id=args.exp_id,
                load_best=args.load_best,
                load_checkpoint=args.load_checkpoint,
                load_last_checkpoint=args.load_last_checkpoint,
            )
            if args.no_vecnormalize:  # declined: a checkpoint without statistics of its own is not refused then
                stats_path = None
            else:
                stats_path = Path(args.vecnormalize) if args.vecnormalize else zoo_vec_normalize_path(model_path, args.env)
        elif args.model:
            model_path, stats_path = Path(args.model), Path(args.vecnormalize) if args.vecnormalize else None
            beside = vec_normalize_beside(model_path) if stats_path is None and not args.no_vecnormalize else []
            if beside:  # an actor fed raw observations would be verified against predict on raw ones, and pass
                raise ExportError(
                    f"{', '.join(map(str, beside))} beside {model_path}: the model was likely trained under VecNormalize; "
                    f"give --vecnormalize {beside[0]} to export with its statistics, or --no-vecnormalize to export without"
                )
        else:
            parser.error("give a model .zip, or --env (with -f) for an RL Zoo run")
        if args.no_vecnormalize:
            stats_path = None
        model = load_model(model_path, args.algo)
        if args.channels_last and not channels_first_images(model.observation_space):
            raise ExportError(
                f"--channels-last: {model_path}'s observation space {model.observation_space} has no image input"
            )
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
        tmp = new_temporary_file(output.parent, output.name)  # a plain open's permissions, not mkstemp's 0600
        try:
            try:
                export_onnx(model, tmp, vec_normalize, opset=args.opset, channels_last=args.channels_last)
                max_difference = verify(model, tmp, vec_normalize, n=args.n_verify, channels_last=args.channels_last)
            except ImportError as missing:  # onnx or onnxruntime: the message names the extra (exit 1 means a mismatch)
                raise ExportError(str(missing)) from missing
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
