"""The Hydra configs: every group option composes against its schema, and bad keys or values fail by name."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import ConfigCompositionException, HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from landscape_gym.config import Config, PPOConfig, register_configs, validate

CONF = Path(__file__).resolve().parents[1] / "conf"


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


@pytest.fixture(autouse=True)
def hydra_module():
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="landscape_gym.conf", version_base="1.3"):
        yield
    GlobalHydra.instance().clear()


def test_default_config_is_typed_and_valid():
    cfg = compose("config")
    validate(cfg)
    obj = OmegaConf.to_object(cfg)
    assert isinstance(obj, Config) and isinstance(obj.algo, PPOConfig)
    assert (cfg.env.id, cfg.env.control_hz, cfg.wrappers.determinism.enabled) == ("Hopper-v5", 20.0, True)


@pytest.mark.parametrize("group", ["env", "algo", "landscape"])
def test_every_option_composes(group):
    found = options(group)
    assert len(found) >= 3
    for name in found:
        overrides = [f"{group}={name}"] + (["env.id=Pendulum-v1"] if (group, name) == ("env", "gym") else [])
        cfg = compose("config", overrides=overrides)
        validate(cfg)
        OmegaConf.to_object(cfg)


def test_env_group_has_the_paper_envs_at_20_hz():
    for name, env_id in [("hopper", "Hopper-v5"), ("walker2d", "Walker2d-v5"), ("halfcheetah", "HalfCheetah-v5"),
                         ("humanoid", "Humanoid-v5")]:
        cfg = compose("config", overrides=[f"env={name}"])
        assert (cfg.env.id, cfg.env.control_hz) == (env_id, 20.0)


def test_wrappers_compose_as_a_list():
    every = [w for w in options("wrappers") if w != "none"]
    cfg = compose("config", overrides=[f"wrappers=[{','.join(every)}]"])
    assert all(cfg.wrappers[w].enabled for w in every)
    cfg = compose("config", overrides=["wrappers=none"])
    assert not any(cfg.wrappers[w].enabled for w in every)


@pytest.mark.parametrize("name", options("experiment"))
def test_every_experiment_composes(name):
    cfg = compose("config", overrides=[f"experiment={name}"], return_hydra_config=True)
    OmegaConf.to_object(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]))


def test_mujoco_study_sweeps_the_paper_grid_and_full_scale_is_one_override_away():
    small = compose("config", overrides=["experiment=mujoco_study"], return_hydra_config=True)
    params = small.hydra.sweeper.params
    assert params.horizon_s == "1,5,10,20" and params.algo == "cmaes,ppo,sac" and "hopper" in params.env
    assert small.hydra.launcher.n_jobs == 2
    full = compose("config", overrides=["experiment=mujoco_study_full"], return_hydra_config=True)
    assert full.total_timesteps == 5_000_000 and full.landscape.final_resolution == 101
    assert full.hydra.sweeper.params.seed == "range(10)"


@pytest.mark.parametrize("launcher", ["basic", "joblib", "local2"])
def test_launchers_compose(launcher):
    cfg = compose("config", overrides=[f"hydra/launcher={launcher}"], return_hydra_config=True)
    assert "_target_" in cfg.hydra.launcher


@pytest.mark.parametrize("override, key", [
    ("algo.lerning_rate=1", "lerning_rate"),
    ("seed=abc", "seed"),
    ("landscape.resolutoin=5", "resolutoin"),
    ("wrappers.alive_bonus.bonus=much", "bonus"),
    ("env=hoper", "hoper"),
])
def test_a_wrong_key_or_type_fails_with_hydras_message_naming_it(override, key):
    with pytest.raises((ConfigCompositionException, HydraException, OmegaConfBaseException), match=key):
        compose("config", overrides=[override])


@pytest.mark.parametrize("overrides, key", [
    (["algo=cmaes", "algo.variant=ful"], "algo.variant"),
    (["landscape.normalization=filtr"], "landscape.normalization"),
    (["total_timesteps=0"], "total_timesteps"),
    (["env=gym", "env.id=NoSuchEnv-v0"], "env.id"),
    (["algo=cmaes", "algo.parameterization=spline"], "algo.n_knots"),
    (["+budgets.dqn=5"], "budgets"),
])
def test_a_wrong_value_fails_validation_naming_the_key(overrides, key):
    cfg = compose("config", overrides=overrides)
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        validate(cfg)
