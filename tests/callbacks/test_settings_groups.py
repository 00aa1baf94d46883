"""The settings groups of the loop logger and the SB3 callback: the same settings as the plain keywords."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from landscape_gym.callbacks import LandscapeLogger
from landscape_gym.callbacks.settings import GROUPS, Cadence, Execution, SliceSettings, Storage

# The logger's keywords that are no setting of a group: what the loop or the adapter gives, the env, and the groups.
NOT_GROUPED = {"eval_env", "writer", "total_timesteps", "output", "params", "obs_transform", "algorithm", "env_kwargs",
               "verbose", "owner", *GROUPS}


def test_every_setting_is_in_one_group_with_the_loggers_default():
    params = inspect.signature(LandscapeLogger).parameters
    grouped: dict[str, str] = {}
    for keyword, cls in GROUPS.items():
        for field in dataclasses.fields(cls):
            assert field.name not in grouped, f"{field.name} is in {grouped.get(field.name)} and {keyword}"
            grouped[field.name] = keyword
            assert field.name in params, f"{cls.__name__}.{field.name} is no keyword of LandscapeLogger"
            assert field.default == params[field.name].default, (
                f"{cls.__name__}.{field.name} defaults to {field.default!r}, the logger to "
                f"{params[field.name].default!r}")
    assert set(params) - NOT_GROUPED == set(grouped), "a logger keyword is in no settings group"


def _settings(logger: LandscapeLogger) -> dict:
    return {name: getattr(logger, name) for name in ("every_timesteps", "resolution", "extent", "n_episodes",
                                                     "max_steps", "seed", "at_start", "mode", "max_eval_seconds",
                                                     "save_model")}


def test_groups_give_what_the_plain_keywords_give(tmp_path):
    plain = LandscapeLogger("Pendulum-v1", log_dir=tmp_path / "a", every_timesteps=64, resolution=5, extent=0.5,
                            n_episodes=2, max_steps=20, seed=3, at_start=False, mode="sync", save_model=False,
                            max_eval_seconds=30.0)
    grouped = LandscapeLogger(
        "Pendulum-v1", slices=SliceSettings(resolution=5, extent=0.5, n_episodes=2, max_steps=20, seed=3),
        cadence=Cadence(every_timesteps=64, at_start=False), execution=Execution(mode="sync", max_eval_seconds=30.0),
        storage=Storage(log_dir=str(tmp_path / "b"), save_model=False))
    assert _settings(plain) == _settings(grouped)
    plain.close(0)
    grouped.close(0)


def test_a_group_and_one_of_its_keywords_is_an_error_naming_both(tmp_path):
    with pytest.raises(TypeError, match=r"give `resolution` or `slices=` \(a SliceSettings holds it\), not both"):
        LandscapeLogger("Pendulum-v1", log_dir=tmp_path, resolution=5, slices=SliceSettings())


def test_a_group_of_the_wrong_type_is_named(tmp_path):
    with pytest.raises(TypeError, match="`cadence` should be a Cadence or None. Received dict"):
        LandscapeLogger("Pendulum-v1", log_dir=tmp_path, cadence={"every_timesteps": 10})


def test_a_groups_bad_value_is_refused_as_the_keyword_is(tmp_path):
    with pytest.raises(ValueError, match="`every_timesteps` should be"):
        LandscapeLogger("Pendulum-v1", log_dir=tmp_path, cadence=Cadence(every_timesteps=0))


def test_the_sb3_callback_takes_the_groups(tmp_path):
    from landscape_gym.callbacks.sb3 import LandscapeCallback

    cb = LandscapeCallback("Pendulum-v1", slices=SliceSettings(resolution=3, max_steps=10),
                           cadence=Cadence(every_timesteps=32), storage=Storage(log_dir=str(tmp_path)))
    assert (cb.resolution, cb.every_timesteps, cb.max_steps) == ((3, 3), 32, 10)
    assert "slices" in inspect.signature(LandscapeCallback).parameters
