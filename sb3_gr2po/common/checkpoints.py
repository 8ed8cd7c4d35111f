"""The file names of SB3's ``CheckpointCallback`` and RL Zoo's best model, read back: the VecNormalize statistics of each."""

from __future__ import annotations

import re
from pathlib import Path

#: ``CheckpointCallback(name_prefix="rl_model")``'s model file at step N
CHECKPOINT = re.compile(r"^rl_model_(\d+)_steps\.zip$")


#: RL Zoo's best model (its ``EvalCallback(best_model_save_path=...)``), and the VecNormalize statistics
#: GR2PO's zoo registration saves beside it at each new best (the zoo keeps only the run's latest ones)
BEST_MODEL = "best_model.zip"
BEST_VECNORMALIZE = "best_model_vecnormalize.pkl"


def checkpoint_vecnormalize(model_path: str | Path) -> Path | None:
    """
    The statistics saved with a checkpoint: ``CheckpointCallback(save_vecnormalize=True)``'s
    ``rl_model_vecnormalize_<N>_steps.pkl`` beside ``rl_model_<N>_steps.zip``, or, beside the zoo's
    ``best_model.zip``, the ``best_model_vecnormalize.pkl`` GR2PO's zoo registration saves with it.

    :param model_path: a model file
    :return: that statistics file, when ``model_path`` is a checkpoint or a best model and the file exists
    """
    model_path = Path(model_path)
    match = CHECKPOINT.match(model_path.name)
    if match is not None:
        stats = model_path.with_name(f"rl_model_vecnormalize_{match.group(1)}_steps.pkl")
    elif model_path.name == BEST_MODEL:
        stats = model_path.with_name(BEST_VECNORMALIZE)
    else:
        return None
    return stats if stats.is_file() else None
