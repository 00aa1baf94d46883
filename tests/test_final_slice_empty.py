"""A final slice with no finite value (every point failed) is skipped with a warning: the trained model or the best
sequence stands, and the run's summary says why its slice is missing."""

from __future__ import annotations

import logging

import numpy as np
from omegaconf import OmegaConf

from landscape_gym.cli import train_cmaes
from landscape_gym.grid.slicing import EmptySliceError
from landscape_gym.objectives.synthetic import IllConditionedQuadratic


def test_an_all_nan_final_slice_is_skipped_with_its_reason(compose_config, tmp_path, monkeypatch, caplog):
    cfg = OmegaConf.to_object(compose_config("config", overrides=["env=pendulum", "algo=cmaes"]))

    def failing_slice(*args, **kwargs):
        raise EmptySliceError("every value of the slice is NaN (25 points)", landscape=None)

    monkeypatch.setattr(train_cmaes, "take_slice", failing_slice)
    result = type("Result", (), {"xbest": np.zeros(3), "simulated_steps": 10})()
    with caplog.at_level(logging.WARNING):
        out = train_cmaes._final_slice(cfg, IllConditionedQuadratic(dim=3), result, 10, tmp_path, writer=None)
    assert out == {"final_landscape": None, "final_landscape_error": "every value of the slice is NaN (25 points)"}
    assert "final slice skipped: every value of the slice is NaN" in caplog.text
    assert not (tmp_path / "final_landscape.npz").exists()
