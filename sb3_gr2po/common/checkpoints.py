"""The file names of SB3's ``CheckpointCallback``, read back: which VecNormalize statistics go with a checkpoint."""

from __future__ import annotations

import re
from pathlib import Path

#: ``CheckpointCallback(name_prefix="rl_model")``'s model file at step N
CHECKPOINT = re.compile(r"^rl_model_(\d+)_steps\.zip$")


def checkpoint_vecnormalize(model_path: str | Path) -> Path | None:
    """
    The statistics ``CheckpointCallback(save_vecnormalize=True)`` saved with a checkpoint
    ``rl_model_<N>_steps.zip``: ``rl_model_vecnormalize_<N>_steps.pkl`` beside it.

    :param model_path: a model file
    :return: that statistics file, when ``model_path`` is a checkpoint and the file exists
    """
    model_path = Path(model_path)
    match = CHECKPOINT.match(model_path.name)
    if match is None:
        return None
    stats = model_path.with_name(f"rl_model_vecnormalize_{match.group(1)}_steps.pkl")
    return stats if stats.is_file() else None
