"""The action-std diagnostic reads the std of the model a run folder holds, checkpoint first."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch as th

from sb3_gr2po import GR2PO
from sb3_gr2po.benchmark.action_std import main, measure


def _model(log_std: list[float]) -> GR2PO:
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, seed=0, device="cpu")
    with th.no_grad():
        model.policy.log_std.copy_(th.tensor(log_std))
    return model


def test_the_std_of_a_finished_run_and_of_a_run_in_flight(tmp_path):
    work = tmp_path / "smoke"  # a suite's folder in the runner's work directory
    finished = work / "Pendulum-v1__gr2po__default__seed1__20000"
    finished.mkdir(parents=True)
    _model([np.log(0.25)]).save(finished / "final.zip")
    assert measure(finished)["action_std"] == [0.25]

    in_flight = work / "Pendulum-v1__gr2po__default__seed2__20000"
    (in_flight / "checkpoint-16").mkdir(parents=True)
    _model([np.log(0.5)]).save(in_flight / "checkpoint-16" / "model.zip")
    _model([np.log(0.9)]).save(in_flight / "final.zip")  # an older file: the state's checkpoint wins
    (in_flight / "state.json").write_text(json.dumps({"folder": "checkpoint-16", "timesteps": 16}))
    result = measure(in_flight)
    assert result["action_std"] == [0.5] and result["model"] == f"{in_flight.name}/checkpoint-16/model.zip"

    older = work / "Pendulum-v1__gr2po__default__seed3__20000"  # an older runner's loose checkpoint, no folder
    older.mkdir()
    _model([np.log(0.75)]).save(older / "checkpoint.zip")
    (older / "state.json").write_text(json.dumps({"timesteps": 8}))
    result = measure(older)
    assert result["action_std"] == pytest.approx([0.75]) and result["model"] == f"{older.name}/checkpoint.zip"

    out = tmp_path / "out.json"
    main([str(finished), "--out", str(out)])
    main([str(in_flight), "--out", str(out)])  # merged, not replaced
    runs = json.loads(out.read_text())["runs"]
    assert {name: run["action_std_mean"] for name, run in runs.items()} == {finished.name: 0.25, in_flight.name: 0.5}


def test_a_folder_that_is_not_a_run_is_refused(tmp_path):
    with pytest.raises(ValueError, match="is not a run folder of a suite"):
        measure(tmp_path / "smoke" / "final")
    with pytest.raises(ValueError, match="is not a run folder of a suite"):  # no such suite
        measure(tmp_path / "Pendulum-v1__gr2po__default__seed1__20000")
    empty = tmp_path / "smoke" / "Pendulum-v1__gr2po__default__seed1__20000"
    empty.mkdir(parents=True)
    with pytest.raises(FileNotFoundError, match=r"no final\.zip"):
        measure(empty)
