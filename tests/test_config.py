"""The Hydra configs: every group option composes against its schema, and bad keys or values fail by name.

Also the run's env built from a config: the same wrapper stack, in the same order, as plain data.
"""

from __future__ import annotations

import dataclasses
import json
import pickle
import typing
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import ConfigCompositionException, HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from landscape_gym.callbacks.background import MODES as SLICE_MODES
from landscape_gym.callbacks.faults import ON_ERROR
from landscape_gym.cli import algos as app_algos
from landscape_gym.cli import choices as app_choices
from landscape_gym.cli.config import (
    ALGORITHMS,
    PLANES,
    RUNS,
    CMAESConfig,
    Config,
    PPOConfig,
    SACConfig,
    register_configs,
    validate,
)
from landscape_gym.cli.run_env import env_factory_from_config
from landscape_gym.cmaes import VARIANTS
from landscape_gym.engines import ENGINES
from landscape_gym.envs.factory import EnvFactory
from landscape_gym.grid.planes import NORMALIZATIONS
from landscape_gym.wrappers import exp_reward, pd_control, termination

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


def test_mujoco_smoke_sweeps_the_paper_grid_and_full_scale_is_one_override_away():
    small = compose("config", overrides=["experiment=mujoco_smoke"], return_hydra_config=True)
    params = small.hydra.sweeper.params
    assert params.horizon_s == "1,5,10,20" and params.algo == "cmaes,ppo,sac" and "hopper" in params.env
    assert small.hydra.launcher.n_jobs == 2 and small.hydra.sweep.dir.startswith("outputs/mujoco_smoke/")
    full = compose("config", overrides=["experiment=mujoco_study_full"], return_hydra_config=True)
    assert full.total_timesteps == 5_000_000 and full.landscape.final_resolution == 101
    assert full.hydra.sweeper.params.seed == "range(10)" and full.hydra.launcher.n_jobs == -1
    # a cluster launcher replaces joblib without a key of joblib's left over
    basic = compose("config", overrides=["experiment=mujoco_study_full", "hydra/launcher=basic"],
                    return_hydra_config=True)
    assert "n_jobs" not in basic.hydra.launcher
    # Its own budgets replace the smoke test's (a mapping merges key by key): 5 million steps for every method.
    assert set(full.budgets.values()) == {5_000_000} and len(full.budgets) == 3


def test_fig17_humanoid_sweeps_three_methods_over_three_horizons_in_folders_named_by_the_algo_option():
    cfg = compose("config", overrides=["experiment=fig17_humanoid"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert (params.horizon_s, params.algo, params.seed) == ("1,5,10", "cmaes_sep,cmaes_spline,ppo", "0,1")
    assert (cfg.env.id, cfg.env.control_hz, cfg.wrappers.determinism.enabled) == ("Humanoid-v5", 20.0, True)
    assert cfg.landscape.final_resolution == 11 and cfg.landscape.every_timesteps >= 10**12
    assert not cfg.budgets and cfg.hydra.launcher.n_jobs == 2
    # cmaes_sep and cmaes_spline are both algo.name=cmaes: the run folders are named by the option
    assert "${hydra:runtime.choices.algo}" in OmegaConf.to_container(cfg.hydra.sweep)["subdir"]
    assert cfg.hydra.sweep.dir.startswith("outputs/fig17_humanoid/")
    spline = compose("config", overrides=["experiment=fig17_humanoid", "algo=cmaes_spline"]).algo
    assert (spline.variant, spline.parameterization, spline.knots_per_second, spline.n_knots) == (
        "sep", "spline", 4.0, None)


def test_mujoco_landscapes_is_the_reduced_fig24_fig25_sweep():
    cfg = compose("config", overrides=["experiment=mujoco_landscapes"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert (params.env, params.horizon_s, params.algo, str(params.seed)) == (
        "walker2d,humanoid", "1,5,10,20", "cmaes_sep,ppo,sac", "0")
    assert cfg.landscape.final_resolution == 15 and cfg.landscape.blur == 1.0
    assert cfg.budgets.cmaes >= 30 * 400  # one generation of 20 s humanoid episodes (popsize 30 at d = 6,800)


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
    (["total_timesteps=0"], "total_timesteps"),
    (["env=gym", "env.id=NoSuchEnv-v0"], "env.id"),
    (["algo=cmaes", "algo.parameterization=spline"], "algo.n_knots"),
    (["+budgets.ppo=0"], "budgets.ppo"),
    (["algo=cmaes", "landscape.normalization=filter"], "landscape.normalization"),
    (["algo=cmaes_spline", "algo.n_knots=5"], "algo.knots_per_second"),
    (["algo=cmaes", "algo.knots_per_second=4"], "algo.knots_per_second"),
])
def test_a_wrong_value_fails_validation_naming_the_key(overrides, key):
    cfg = compose("config", overrides=overrides)
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        validate(cfg)


# -- choices fail at compose time, naming the allowed values ---------------------------------------------------
# Every Enum-typed field: (key, overrides that select its schema, the module constant its Enum is built from).
CHOICES = [
    ("run", [], RUNS),
    ("landscape.plane", [], PLANES),
    ("algo.name", [], ALGORITHMS),
    ("algo.variant", ["algo=cmaes"], VARIANTS),
    ("algo.parameterization", ["algo=cmaes"], ("actions", "spline")),  # PD targets: the wrappers=pd option
    ("algo.engine", ["algo=cmaes"], ENGINES),
    ("landscape.normalization", [], ("auto", *NORMALIZATIONS)),
    ("wrappers.termination.kind", [], tuple(termination.KINDS)),
    ("wrappers.exp_reward.mode", [], exp_reward.MODES),
    ("wrappers.pd.update", [], pd_control.UPDATES),
    ("wrappers.pd.env_action", [], pd_control.ENV_ACTIONS),
    ("landscape.mode", [], SLICE_MODES),
    ("landscape.on_error", [], ON_ERROR),
]


def error_text(e: BaseException) -> str:
    """The messages of an exception and of its causes, as Hydra prints them."""
    parts = []
    while e is not None:
        parts.append(str(e))
        e = e.__cause__ or e.__context__
    return "\n".join(parts)


@pytest.mark.parametrize("key, overrides, allowed", CHOICES, ids=[c[0] for c in CHOICES])
def test_a_misspelt_choice_fails_at_compose_time_listing_the_allowed_values(key, overrides, allowed):
    with pytest.raises(ConfigCompositionException) as info:
        compose("config", overrides=[*overrides, f"{key}=nosuch"])
    text = error_text(info.value)
    assert f"{key}=nosuch" in text and f"full_key: {key}" in text, text
    assert f"Invalid value 'nosuch', expected one of [{', '.join(allowed)}]" in text, text


def test_a_misspelt_budget_key_fails_at_compose_time_listing_the_algorithms():
    with pytest.raises(ConfigCompositionException) as info:
        compose("config", overrides=["+budgets.dqn=5"])
    text = error_text(info.value)
    assert "full_key: budgets.dqn" in text and f"valid: [{', '.join(ALGORITHMS)}]" in text, text


def _choice_fields(cls: type, prefix: str = "") -> set[str]:
    """Dotted keys of the Enum-typed fields (optional ones too) of a schema and of the schemas nested in it."""
    found = set()
    for name, hint in typing.get_type_hints(cls).items():
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        hint = args[0] if len(args) == 1 else hint  # Optional[X] -> X
        if isinstance(hint, type) and issubclass(hint, app_choices.Choice):
            found.add(prefix + name)
        elif isinstance(hint, type) and dataclasses.is_dataclass(hint):
            found |= _choice_fields(hint, f"{prefix}{name}.")
    return found


def test_every_choice_field_is_an_enum_and_is_covered_above():
    algos = (CMAESConfig, *(getattr(app_algos, f"{app_algos.SB3_CLASSES[a]}Config") for a in app_algos.SB3_CLASSES))
    fields = _choice_fields(Config) | {"algo." + k for c in algos for k in _choice_fields(c)}
    assert fields == {key for key, _, _ in CHOICES}


def test_a_choice_reaches_the_code_as_the_same_string():
    cfg = OmegaConf.to_object(compose("config", overrides=["algo=cmaes", "algo.variant=sep"]))
    assert cfg.algo.variant == "sep" and f"{cfg.algo.variant}" == "sep" and str(cfg.algo.variant) == "sep"
    assert json.dumps({"v": cfg.algo.variant}) == '{"v": "sep"}'
    assert pickle.loads(pickle.dumps(cfg.algo.variant)) == "sep"
    cfg = compose("config", overrides=["algo=sac"])
    assert OmegaConf.to_yaml(cfg).count("name: sac") == 1  # printed by name, as the YAML writes it


# -- the run's env from its config --------------------------------------------------------------------------------
EVERY_WRAPPER = ["env=hopper", "wrappers=[pd,determinism,termination,exp_reward,alive_bonus]",
                 "wrappers.alive_bonus.termination_penalty=3.0", "wrappers.pd.kp=2.0"]


def old_stack(env_cfg, w, horizon, seed):
    """The stack as the app built it by hand before the env factory: gym.make at the rate, then the wrappers."""
    from landscape_gym.envs.factory import EnvFactory as Base
    from landscape_gym.wrappers import (
        AliveBonus,
        DeterministicReset,
        ExponentiatedReward,
        HealthyRangeTermination,
        ObservationBoundsTermination,
        TargetStateActions,
    )

    e = Base(env_cfg.id, kwargs=env_cfg.kwargs, control_hz=env_cfg.control_hz, max_episode_steps=horizon)()
    e = TargetStateActions(e, kp=w.pd.kp, kd=w.pd.kd, update=w.pd.update, env_action=w.pd.env_action)
    zero = any(hasattr(e.unwrapped, n) for n in ("_reset_noise_scale", "reset_noise_scale"))
    e = DeterministicReset(e, seed=seed, zero_reset_noise=zero)
    t = w.termination
    if t.kind == "healthy_range":
        ranges = {(int(k) if str(k).lstrip("-").isdigit() else k): (float(v[0]), float(v[1]))
                  for k, v in t.qpos_ranges.items()}
        e = HealthyRangeTermination(e, qpos_ranges=ranges or None, use_env_is_healthy=t.use_env_is_healthy)
    else:
        e = ObservationBoundsTermination(e, low=t.low or -np.inf, high=t.high or np.inf, indices=t.indices)
    r = w.exp_reward
    e = ExponentiatedReward(e, cost_terms=r.cost_terms, weights=dict(r.weights) or None, mode=r.mode,
                            cost_kwargs=dict(r.cost_kwargs) or None)
    return AliveBonus(e, bonus=w.alive_bonus.bonus, termination_penalty=w.alive_bonus.termination_penalty)


def wrapper_classes(env) -> list[str]:
    names = []
    while hasattr(env, "env"):
        if type(env).__module__.startswith("landscape_gym"):
            names.append(type(env).__name__)
        env = env.env
    return names[::-1]  # innermost first


def rollout(env, n: int = 30) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=123)
    space = env.action_space
    actions = np.clip(np.random.default_rng(0).normal(0.0, 0.05, (n, *space.shape)), space.low, space.high)
    observations, rewards = [obs], []
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.asarray(observations), np.asarray(rewards)


@pytest.mark.parametrize("termination_overrides, termination_class", [
    ([], "HealthyRangeTermination"),
    (["wrappers.termination.kind=observation_bounds", "wrappers.termination.indices=[0]",
      "wrappers.termination.low=[1.21]"], "ObservationBoundsTermination"),
])
def test_env_factory_from_config_builds_the_same_stack_as_before(termination_overrides, termination_class):
    cfg = OmegaConf.to_object(compose("config", overrides=[*EVERY_WRAPPER, *termination_overrides]))
    cfg.wrappers.termination.qpos_ranges = {"rootz": [0.7, 2.0], "2": [-1.0, 1.0]}  # a joint name, a qpos index
    make = env_factory_from_config(cfg.env, cfg.wrappers, max_episode_steps=40, seed=cfg.seed)
    expected = ["TargetStateActions", "DeterministicReset", termination_class, "ExponentiatedReward", "AliveBonus"]
    assert [spec.cls.rpartition(":")[2] for spec in make.wrappers] == expected
    new, old = make(), old_stack(cfg.env, cfg.wrappers, 40, cfg.seed)
    assert wrapper_classes(new) == wrapper_classes(old) == expected
    (obs_new, rew_new), (obs_old, rew_old) = rollout(new), rollout(old)
    np.testing.assert_array_equal(obs_new, obs_old)  # bitwise: the same wrappers with the same arguments
    np.testing.assert_array_equal(rew_new, rew_old)
    assert new.unwrapped.frame_skip == 25 and new.spec.max_episode_steps == 40
    # Plain data: it round-trips through to_dict/from_dict, JSON and pickle.
    data = make.to_dict()
    assert EnvFactory.from_dict(data) == make
    assert EnvFactory.from_dict(json.loads(json.dumps(data, allow_nan=False))) == make
    assert pickle.loads(pickle.dumps(make)) == make
    assert all(type(v) in (str, int, float, bool, list, dict, type(None)) for w in data["wrappers"]
               for v in w["kwargs"].values())


def test_env_factory_from_config_without_wrappers_is_the_bare_env():
    cfg = OmegaConf.to_object(compose("config", overrides=["env=pendulum", "wrappers=none"]))
    make = env_factory_from_config(cfg.env, cfg.wrappers, max_episode_steps=None, seed=0)
    assert make == EnvFactory("landscape_gym/InvertedPendulum-v0", kwargs={"initial_angle": 0.5})
    determinism = OmegaConf.to_object(compose("config", overrides=["env=pendulum"])).wrappers
    spec = env_factory_from_config(cfg.env, determinism, max_episode_steps=None, seed=7).wrappers[0]
    assert spec.to_dict() == {"cls": "landscape_gym.wrappers:DeterministicReset",
                              "kwargs": {"seed": 7, "zero_reset_noise": "auto"}}


# -- the SB3 algorithms: every one with an actor, with SB3's own defaults ---------------------------------------
@pytest.mark.parametrize("name", sorted(app_algos.SB3_CLASSES))
def test_each_sb3_option_composes_to_its_schema_with_the_defaults_of_sb3s_constructor(name):
    import inspect

    cfg = OmegaConf.to_object(compose("config", overrides=[f"algo={name}"]))
    cls = app_algos.sb3_class(name)
    assert type(cfg.algo).__name__ == f"{cls.__name__}Config" and cfg.algo.name == name
    defaults = {k: p.default for k, p in inspect.signature(cls.__init__).parameters.items()}
    kwargs = app_algos.sb3_kwargs(cfg.algo)
    for key, value in kwargs.items():
        if key not in ("policy", "policy_kwargs"):
            assert key in defaults and value == defaults[key], (name, key, value, defaults.get(key))
    assert kwargs["policy_kwargs"] is None and cfg.algo.policy == "MlpPolicy"
    app_algos.check_sb3_config(cfg.algo)  # SB3's defaults are in range


def test_every_sb3_algorithm_with_an_actor_is_an_option():
    import stable_baselines3

    from landscape_gym.objectives.sb3_actor import SUPPORTED_ALGORITHMS

    in_sb3 = {a for a in SUPPORTED_ALGORITHMS if hasattr(stable_baselines3, a)}  # TQC lives in sb3_contrib
    assert {app_algos.SB3_CLASSES[o] for o in options("algo") if not o.startswith("cmaes")} == in_sb3
    assert isinstance(OmegaConf.to_object(compose("config", overrides=["algo=sac"])).algo, SACConfig)


def test_help_lists_the_options_of_each_group_and_no_schema(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "landscape_gym.cli.run", "--help"], cwd=tmp_path, capture_output=True,
                         text=True, check=True).stdout
    section = out.split("== Configuration groups ==")[1].split("== Config ==")[0]
    groups = dict(line.split(": ", 1) for line in section.splitlines() if ": " in line)
    assert groups["algo"].split(", ") == sorted(options("algo")), groups
    assert groups["landscape"].split(", ") == options("landscape")
    assert set(groups) == {"algo", "env", "experiment", "landscape", "wrappers"}
    assert "base_" not in out and out.startswith("landscape-gym:")
