"""Bad command-line input to ``landscape-gym`` and ``landscape-gym-slice``: refused before any work, by name.

Most rows compose the config and call ``validate`` directly (fast); a few run the real commands in a subprocess to
check what a user sees: one line on stderr naming the key, exit code 1, no traceback (``HYDRA_FULL_ERROR=1`` shows
it), nothing trained. The slice command's bad files are real files: a zip of something else, a truncated model, a
text file named ``model.zip``, a broken ``snapshot.json``.
"""

from __future__ import annotations

import errno
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import ConfigCompositionException

from landscape_gym.cli.config import register_configs, validate

# (overrides, the key the message must name, a fragment of what is allowed)
BAD_VALUES = [
    (["seed=-1"], "seed", ">= 0"),
    (["landscape.seed=-3"], "landscape.seed", ">= 0"),
    (["total_timesteps=0"], "total_timesteps", ">= 1"),
    (["threads=0"], "threads", ">= 1"),
    (["checkpoint_every=0"], "checkpoint_every", ">= 1"),
    (["+budgets.ppo=0"], "budgets.ppo", ">= 1"),
    (["horizon_s=0"], "horizon_s", "> 0"),
    (["horizon_s=0.001"], "horizon_s", "less than one control step"),  # Hopper at 20 Hz: 0.05 s per step
    (["env=pendulum", "horizon_s=0.04"], "horizon_s", "less than one control step"),  # 0.1 s per step
    (["horizon_steps=0"], "horizon_steps", ">= 1"),
    (["env.control_hz=0"], "env.control_hz", "> 0"),
    (["env=pendulum", "env.step_seconds=0"], "env.step_seconds", "> 0"),
    (["env=gym", "env.id=NoSuchEnv-v0"], "env.id", "registered"),
    (["landscape.every_timesteps=0"], "landscape.every_timesteps", ">= 1"),
    (["landscape.resolution=2"], "landscape.resolution", ">= 3"),
    (["landscape.final_resolution=1"], "landscape.final_resolution", ">= 3"),
    (["landscape.extent=0"], "landscape.extent", "> 0"),
    (["landscape.extent=-1"], "landscape.extent", "> 0"),
    (["landscape.episodes=0"], "landscape.episodes", ">= 1"),
    (["landscape.final_episodes=0"], "landscape.final_episodes", ">= 1"),
    (["landscape.slices=0"], "landscape.slices", ">= 1"),
    (["landscape.max_overhead=0"], "landscape.max_overhead", "> 0"),
    (["landscape.max_eval_seconds=-1"], "landscape.max_eval_seconds", "> 0"),
    (["landscape.blur=0"], "landscape.blur", "> 0"),
    (["landscape.color_limits=[1,0]"], "landscape.color_limits", "lo < hi"),
    (["landscape.color_limits=[0]"], "landscape.color_limits", "pair"),
    (["landscape.color_limits=last"], "landscape.color_limits", "pair"),
    # PPO (the default algo)
    (["algo.learning_rate=-1"], "algo.learning_rate", "> 0"),
    (["algo.learning_rate=0"], "algo.learning_rate", "> 0"),
    (["algo.n_steps=0"], "algo.n_steps", ">= 1"),
    (["algo.n_steps=1"], "algo.n_steps", "> 1"),  # n_steps x n_envs = 1: SB3 asserts > 1
    (["algo.batch_size=0"], "algo.batch_size", ">= 2"),
    (["algo.batch_size=1"], "algo.batch_size", ">= 2"),  # SB3 asserts batch_size > 1 (advantage normalization)
    (["algo.n_epochs=0"], "algo.n_epochs", ">= 1"),
    (["algo.gamma=1.5"], "algo.gamma", "<= 1"),
    (["algo.gamma=-0.1"], "algo.gamma", ">= 0"),
    (["algo.gae_lambda=2"], "algo.gae_lambda", "<= 1"),
    (["algo.clip_range=0"], "algo.clip_range", "> 0"),
    (["algo.ent_coef=-0.1"], "algo.ent_coef", ">= 0"),
    (["algo.vf_coef=-1"], "algo.vf_coef", ">= 0"),
    (["algo.max_grad_norm=0"], "algo.max_grad_norm", "> 0"),
    (["algo.n_envs=0"], "algo.n_envs", ">= 1"),
    (["algo.policy=FooPolicy"], "algo.policy", "MlpPolicy"),
    # A2C
    (["algo=a2c", "algo.rms_prop_eps=0"], "algo.rms_prop_eps", "> 0"),
    (["algo=a2c", "algo.n_steps=0"], "algo.n_steps", ">= 1"),
    # SAC, TD3, DDPG
    (["algo=sac", "algo.buffer_size=0"], "algo.buffer_size", ">= 1"),
    (["algo=sac", "algo.learning_starts=-1"], "algo.learning_starts", ">= 0"),
    (["algo=sac", "algo.tau=1.5"], "algo.tau", "<= 1"),
    (["algo=sac", "algo.train_freq=0"], "algo.train_freq", ">= 1"),
    (["algo=sac", "algo.gradient_steps=0"], "algo.gradient_steps", ">= 1"),
    (["algo=sac", "algo.batch_size=0"], "algo.batch_size", ">= 1"),
    (["algo=sac", "algo.ent_coef=-0.2"], "algo.ent_coef", "x > 0"),
    (["algo=sac", "algo.ent_coef=auto_0"], "algo.ent_coef", "x > 0"),
    (["algo=sac", "algo.ent_coef=much"], "algo.ent_coef", "'auto'"),
    (["algo=td3", "algo.policy_delay=0"], "algo.policy_delay", ">= 1"),
    (["algo=td3", "algo.target_policy_noise=-0.1"], "algo.target_policy_noise", ">= 0"),
    (["algo=td3", "algo.target_noise_clip=-1"], "algo.target_noise_clip", ">= 0"),
    (["algo=ddpg", "algo.learning_rate=-1e-3"], "algo.learning_rate", "> 0"),
    (["algo=ddpg", "algo.gamma=2"], "algo.gamma", "<= 1"),
    # CMA-ES
    (["algo=cmaes", "algo.sigma0=0"], "algo.sigma0", "> 0"),
    (["algo=cmaes", "algo.popsize=1"], "algo.popsize", ">= 2"),
    (["algo=cmaes", "algo.n_knots=1", "algo.parameterization=spline"], "algo.n_knots", ">= 2"),
    (["algo=cmaes", "algo.parameterization=spline"], "algo.n_knots", "required"),
    (["algo=cmaes", "landscape.normalization=filter"], "landscape.normalization", "unit"),
    # the top level: what SB3 and torch would refuse only when the model is built
    (["seed=4294967296"], "seed", "<= 4294967295"),  # numpy's legacy seeding (SB3's set_random_seed): < 2**32
    (["device=gpu"], "device", "'cuda:0'"),
    # wrappers, by their keys (the wrapper's own message names only its argument)
    (["wrappers=[alive_bonus]", "wrappers.alive_bonus.bonus=nan"], "wrappers.alive_bonus.bonus", "finite number"),
    (["wrappers=[alive_bonus]", "wrappers.alive_bonus.termination_penalty=-1"],
     "wrappers.alive_bonus.termination_penalty", ">= 0"),
    (["wrappers=[termination]", "+wrappers.termination.qpos_ranges.rootz=[2.0,0.7]"],
     "wrappers.termination.qpos_ranges.rootz", "lo < hi"),
    (["wrappers=[termination]", "+wrappers.termination.qvel_ranges.rootz=[1,nan]"],
     "wrappers.termination.qvel_ranges.rootz", "[lo, hi] of numbers"),
    (["wrappers=[termination]", "wrappers.termination.kind=predicate"], "wrappers.termination.predicate",
     "'module:function'"),
]

# Refused when validate makes the env once with its wrapper stack (check_env): (overrides, the key, what is said).
BAD_ENV = [
    (["env=pendulum", "wrappers=[pd]"], "wrappers.pd", "needs a MuJoCo env"),
    (["env=gym", "env.id=CartPole-v1", "horizon_s=null", "algo=sac"], "algo=sac",
     "needs a continuous (Box) action space; env=CartPole-v1 has Discrete(2): use algo=ppo or algo=a2c"),
    (["env=gym", "env.id=CartPole-v1", "horizon_s=null", "algo=td3"], "algo=td3", "use algo=ppo or algo=a2c"),
    (["env=gym", "env.id=CartPole-v1", "horizon_s=null", "algo=cmaes"], "algo=cmaes",
     "needs a continuous (Box) action space"),
    (["wrappers=[termination]", "+wrappers.termination.qpos_ranges.nojoint=[0.5,1]"], "wrappers.termination",
     "Unknown joint 'nojoint'"),
    (["wrappers=[termination]", "wrappers.termination.kind=observation_bounds", "wrappers.termination.low=[1]",
      "wrappers.termination.high=[0]"], "wrappers.termination.low", "<="),
    (["wrappers=[termination]", "wrappers.termination.kind=predicate", "wrappers.termination.predicate=nomod:f"],
     "wrappers.termination.predicate", "nomod"),
    (["wrappers=[exp_reward]", "wrappers.exp_reward.cost_terms=nosuch"], "wrappers.exp_reward.cost_terms",
     "'locomotion'"),
    (["wrappers=[pd]", "wrappers.pd.kp=-1"], "wrappers.pd.kp", ">= 0"),
    (["env=pendulum", "env.control_hz=20"], "env.control_hz", "needs a MuJoCo env"),
    (["+env.kwargs.no_such_argument=1"], "env.id", "no_such_argument"),
    (["env=pendulum", "algo.policy=CnnPolicy"], "algo.policy", "needs image observations"),
    (["env=pendulum", "+algo.policy_kwargs.no_such_argument=1"], "algo.policy_kwargs", "no_such_argument"),
    (["env=pendulum", "algo=sac", "+algo.policy_kwargs.net_arch=abc"], "algo.policy_kwargs", "net_arch"),
    (["env=pendulum", "horizon_s=1", "algo=cmaes", "algo.parameterization=spline", "algo.n_knots=11"],
     "algo.n_knots", "<= the horizon's 10 control steps"),
    (["env=pendulum", "horizon_s=1", "algo=cmaes", "algo.engine=mujoco"], "algo.engine",
     "is not available for env=pendulum"),
]

# Caught by the schema's types when Hydra composes (Hydra's own message names the key).
BAD_AT_COMPOSE = [
    ("seed=1.5", "seed"), ("seed=abc", "seed"), ("seed=null", "seed"), ("seed=[1]", "seed"),
    ("landscape.mode=asink", "landscape.mode"), ("landscape.on_error=ignore", "landscape.on_error"),
    ("algo=dqn", "dqn"), ("algo.n_stepz=3", "n_stepz"), ("resume=maybe", "resume"),
    ("landscape.resolution=2.5", "landscape.resolution"),
]


@pytest.fixture()
def hydra_module():
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="landscape_gym.conf", version_base="1.3"):
        yield
    GlobalHydra.instance().clear()


@pytest.mark.parametrize("overrides, key, allowed", BAD_VALUES, ids=[" ".join(r[0]) for r in BAD_VALUES])
def test_a_bad_value_is_refused_by_validate_naming_the_key_and_what_is_allowed(hydra_module, overrides, key,
                                                                               allowed):
    cfg = compose("config", overrides=overrides)
    with pytest.raises(ValueError) as info:
        validate(cfg)
    message = str(info.value)
    assert f"`{key}`" in message and allowed in message, message
    assert "\n" not in message  # printed as one line


@pytest.mark.parametrize("overrides, key, said", BAD_ENV, ids=[" ".join(r[0]) for r in BAD_ENV])
def test_a_wrapper_or_algorithm_the_env_cannot_take_is_refused_by_validate_naming_the_key(hydra_module, overrides,
                                                                                         key, said):
    with pytest.raises(ValueError) as info:
        validate(compose("config", overrides=overrides))
    message = str(info.value)
    assert message.startswith(f"`{key}`") and said in message and "\n" not in message, message


def test_validate_without_build_env_makes_no_env(hydra_module):
    validate(compose("config", overrides=["env=pendulum", "wrappers=[pd]"]), build_env=False)  # refused only built


@pytest.mark.parametrize("override, key", BAD_AT_COMPOSE, ids=[r[0] for r in BAD_AT_COMPOSE])
def test_a_bad_type_or_choice_fails_when_hydra_composes(hydra_module, override, key):
    with pytest.raises(ConfigCompositionException) as info:
        compose("config", overrides=[override])
    text, e = [], info.value
    while e is not None:
        text.append(str(e))
        e = e.__cause__ or e.__context__
    assert key in "\n".join(text)


def test_every_option_of_every_group_passes_validate(hydra_module):
    conf = Path(__file__).resolve().parents[1] / "conf"
    for group in ("algo", "env", "landscape"):
        for option in sorted(p.stem for p in (conf / group).glob("*.yaml")):
            extra = ["env.id=Pendulum-v1"] if (group, option) == ("env", "gym") else []
            validate(compose("config", overrides=[f"{group}={option}", *extra]))


# -- the command, end to end ------------------------------------------------------------------------------------
def command(args: list[str], cwd: Path, module: str = "landscape_gym.cli.run",
            **env: str) -> subprocess.CompletedProcess:
    full_env = {**os.environ, "MPLBACKEND": "Agg", **env}
    full_env.pop("HYDRA_FULL_ERROR", None) if "HYDRA_FULL_ERROR" not in env else None
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          env=full_env, timeout=300)


@pytest.mark.parametrize("override, key", [("seed=-1", "seed"), ("algo.n_steps=0", "algo.n_steps"),
                                           ("landscape.every_timesteps=0", "landscape.every_timesteps")])
def test_the_command_prints_one_line_and_exits_1_before_any_work(tmp_path, override, key):
    run_dir = tmp_path / "run"
    t0 = time.perf_counter()
    out = command([override, f"hydra.run.dir={run_dir}"], tmp_path)
    seconds = time.perf_counter() - t0
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 1 and len(lines) == 1, out.stderr
    assert lines[0].startswith("landscape-gym: error: ") and f"`{key}`" in lines[0], lines
    assert "Traceback" not in out.stderr + out.stdout
    assert not any((run_dir / name).exists() for name in ("tb", "checkpoints", "landscapes", "summary.json"))
    assert seconds < 30, seconds  # refused after composition, not after minutes of work


@pytest.mark.parametrize("override, names", [("seed=1.5", ["full_key: seed", "Integer"]),
                                             ("algo.lerning_rate=1", ["lerning_rate", "PPOConfig"]),
                                             ("algo=dqn", ["algo/dqn", "ppo; sac; td3"])])
def test_a_composition_error_is_one_line_too(tmp_path, override, names):
    out = command([override, f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 1 and len(lines) == 1 and lines[0].startswith("landscape-gym: error: "), out.stderr
    assert all(n in lines[0] for n in names), lines[0]
    assert not (tmp_path / "run").exists()  # nothing was started


def test_hydra_full_error_shows_the_traceback(tmp_path):
    out = command(["seed=-1", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path, HYDRA_FULL_ERROR="1")
    assert out.returncode != 0 and "Traceback" in out.stderr and "`seed` should be an int >= 0" in out.stderr


# -- landscape-gym-slice ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def snapshot(tmp_path_factory) -> Path:
    """A drop-in LandscapeCallback snapshot folder (model.zip + snapshot.json, no .hydra/) of a tiny PPO."""
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.callbacks.snapshot import save_snapshot, snapshot_document

    torch.set_num_threads(1)
    folder = tmp_path_factory.mktemp("snap") / "step-000000064"
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[4]))
    doc = snapshot_document("PPO", 64, "Pendulum-v1", resolution=(3, 3), extent=1.0, normalization="filter",
                            bias="zero", seed=0, n_episodes=1, deterministic=True, max_steps=10)
    save_snapshot(folder, np.zeros(3), doc, model=model)
    return folder


def slice_main(argv: list[str], capsys) -> tuple[int, str]:
    from landscape_gym.cli.slice import main

    os.environ.pop("HYDRA_FULL_ERROR", None)
    with pytest.raises(SystemExit) as info:
        main(argv)
    return info.value.code, capsys.readouterr().err


def corrupt(folder: Path, name: str, data: bytes) -> Path:
    target = folder / name
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(data)
    return target


def test_slice_of_a_snapshot_folder_without_hydra_config_with_options_in_any_order(snapshot, tmp_path):
    from landscape_gym.cli.slice import _parser, main
    from landscape_gym.grid.landscape import load_landscape

    args = _parser().parse_intermixed_args(["--resolution", "3", str(snapshot), "landscape.extent=2", "--no-progress"])
    assert (args.resolution, args.checkpoint, args.overrides) == (3, str(snapshot), ["landscape.extent=2"])
    main([str(snapshot), "--resolution", "3", "--no-progress", "--out", str(tmp_path / "out")])
    ls = load_landscape(tmp_path / "out" / "landscape")
    assert ls.values.shape == (3, 3) and np.isfinite(ls.values).all() and ls.plane.normalization == "filter"


@pytest.mark.parametrize("case", ["not a zip", "truncated", "zip of something else", "empty"])
def test_slice_refuses_a_bad_model_zip_naming_the_path(snapshot, tmp_path, capsys, case):
    data = (snapshot / "model.zip").read_bytes()
    import io
    import zipfile

    other = io.BytesIO()
    with zipfile.ZipFile(other, "w") as z:
        z.writestr("readme.txt", "hello")
    content = {"not a zip": b"model weights, honest", "truncated": data[: len(data) // 2],
               "zip of something else": other.getvalue(), "empty": b""}[case]
    folder = tmp_path / "step-000000064"
    folder.mkdir()
    (folder / "snapshot.json").write_bytes((snapshot / "snapshot.json").read_bytes())
    path = corrupt(folder, "model.zip", content)
    code, err = slice_main([str(path), "--resolution", "3", "--no-progress"], capsys)
    assert code == 1 and err.count("\n") == 1 and err.startswith("landscape-gym-slice: error: "), err
    assert str(path) in err, err


@pytest.mark.parametrize("content, fragment", [(b"{not json", "cannot be read as JSON"),
                                               (b'{"format": 9}', "format 1"), (b"[1, 2]", "format 1"),
                                               (b'{"format": 1, "algorithm": "PPO"}', "lacks")])
def test_slice_refuses_a_broken_snapshot_json_naming_it(snapshot, tmp_path, capsys, content, fragment):
    folder = tmp_path / "step-000000064"
    folder.mkdir()
    (folder / "model.zip").write_bytes((snapshot / "model.zip").read_bytes())
    corrupt(folder, "snapshot.json", content)
    code, err = slice_main([str(folder), "--resolution", "3"], capsys)
    assert code == 1 and str(folder / "snapshot.json") in err and fragment in err, err


def test_slice_refuses_an_unrebuildable_eval_env_in_a_snapshot(snapshot, tmp_path, capsys):
    import json

    folder = tmp_path / "step-000000064"
    folder.mkdir()
    (folder / "model.zip").write_bytes((snapshot / "model.zip").read_bytes())
    doc = json.loads((snapshot / "snapshot.json").read_text())
    doc["eval_env"] = {"factory": "no_such_module:make_env"}
    (folder / "snapshot.json").write_text(json.dumps(doc))
    code, err = slice_main([str(folder), "--resolution", "3"], capsys)
    assert code == 1 and "snapshot.json" in err and "no_such_module" in err, err


@pytest.mark.parametrize("content", [b"not an npz", b"PK\x03\x04 truncated"])
def test_slice_refuses_a_bad_trajectory_npz_naming_the_path(tmp_path, capsys, content):
    run = tmp_path / "run"
    corrupt(run, ".hydra/config.yaml", b"{}\n")
    path = corrupt(run, "trajectory.npz", content)
    code, err = slice_main([str(path), "--resolution", "3"], capsys)
    assert code == 1 and str(path) in err, err


@pytest.mark.parametrize("argv, key", [(["--resolution", "2"], "--resolution"), (["--extent", "0"], "--extent"),
                                       (["--episodes", "0"], "--episodes"), (["--seed", "-1"], "--seed"),
                                       (["--blur", "-1"], "--blur")])
def test_slice_refuses_a_bad_option_naming_it(snapshot, capsys, argv, key):
    code, err = slice_main([str(snapshot), *argv], capsys)
    assert code == 1 and f"`{key}`" in err and err.count("\n") == 1, err


def test_slice_refuses_overrides_for_a_snapshot_without_a_run_config(snapshot, capsys):
    code, err = slice_main([str(snapshot), "landscape.extent=2", "--resolution", "3"], capsys)
    assert code == 1 and "landscape.extent=2" in err and "--extent" in err, err


def test_slice_refuses_a_missing_file(tmp_path, capsys):
    code, err = slice_main([str(tmp_path / "nothing" / "model.zip")], capsys)
    assert code == 1 and "no checkpoint at" in err and "nothing" in err


@pytest.mark.slow
def test_slice_refuses_a_misspelt_override_in_one_line(tmp_path):
    """A run folder of the real command, then a typo: the message names the key, without Hydra's traceback."""
    run_dir = tmp_path / "run"
    tiny = ["env=pendulum", "horizon_s=1", "total_timesteps=64", "algo.n_steps=32", "algo.batch_size=32",
            "algo.n_epochs=1", "+algo.policy_kwargs.net_arch=[4]", "landscape.resolution=3", "landscape.slices=1",
            "landscape.final_resolution=null", "progress=false", "landscape.mode=sync", f"hydra.run.dir={run_dir}"]
    assert command(tiny, tmp_path).returncode == 0
    out = command(["--resolution", "3", str(run_dir / "model.zip"), "landscape.extnt=0.5"], tmp_path,
                  module="landscape_gym.cli.slice")
    assert out.returncode == 1 and out.stderr.count("\n") == 1, out.stderr
    assert "landscape.extnt" in out.stderr and "Traceback" not in out.stderr
    out = command([str(run_dir / "model.zip"), "landscape.extent=0.5", "--resolution", "3", "--no-progress",
                   "--out", str(tmp_path / "o")], tmp_path, module="landscape_gym.cli.slice")
    assert out.returncode == 0 and (tmp_path / "o" / "landscape.npz").exists(), out.stderr


# -- every stage of landscape-gym: one line, exit code 1, no traceback ------------------------------------------
# (overrides, the whole line on stderr as a regular expression): errors found after the config composed, when the env
# is made with its wrappers and the policy is built, before any training.
AFTER_COMPOSE = [
    (["env=pendulum", "wrappers=[pd]"],
     r"`wrappers\.pd` \(TargetStateActions\) cannot wrap env=pendulum: `TargetStateActions` needs a MuJoCo env .*"),
    (["env=gym", "env.id=CartPole-v1", "horizon_s=null", "algo=cmaes"],
     re.escape("`algo=cmaes` needs a continuous (Box) action space; env=CartPole-v1 has Discrete(2): use algo=ppo or "
               "algo=a2c")),
    (["env=gym", "env.id=CartPole-v1", "horizon_s=null", "algo=sac"],
     re.escape("`algo=sac` needs a continuous (Box) action space; env=CartPole-v1 has Discrete(2): use algo=ppo or "
               "algo=a2c")),
    (["wrappers=[termination]", "+wrappers.termination.qpos_ranges.rootz=[2.0,0.7]"],
     re.escape("`wrappers.termination.qpos_ranges.rootz` should be a pair [lo, hi] with lo < hi. Received [2.0, 0.7]")),
    (["env=pendulum", "wrappers=[alive_bonus]", "wrappers.alive_bonus.bonus=nan"],
     re.escape("`wrappers.alive_bonus.bonus` should be a finite number. Received nan")),
    (["env=gym"], re.escape("`env.id` is required and has no value: give env.id=...")),
    (["device=gpu"], re.escape("`device` should be 'auto' or a torch device ('cpu', 'cuda', 'cuda:0', 'mps'). "
                               "Received 'gpu'")),
    (["seed=4294967296"], re.escape("`seed` should be an int >= 0 and <= 4294967295. Received 4294967296")),
    (["env=pendulum", "algo.policy=CnnPolicy"],
     re.escape("`algo.policy`=CnnPolicy needs image observations (a uint8 Box of shape (H, W, C)); env=pendulum has "
               "Box(-inf, inf, (2,), float64): use algo.policy=MlpPolicy")),
    (["env=pendulum", "+algo.policy_kwargs.no_such_argument=1"],
     re.escape("`algo.policy_kwargs`={'no_such_argument': 1} cannot build the PPO policy ActorCriticPolicy on "
               "env=pendulum (Box(-inf, inf, (2,), float64) observations): ") + r".*'no_such_argument'"),
    (["+env.kwargs.no_such_argument=1"], r"`env\.id`='Hopper-v5' with env\.kwargs=\{'no_such_argument': 1\} cannot "
                                         r"be made: .*no_such_argument.*"),
    (["env=pendulum", "env.control_hz=20"], r"`env\.control_hz` needs a MuJoCo env .*"),
]


@pytest.mark.parametrize("overrides, line", AFTER_COMPOSE, ids=[" ".join(r[0]) for r in AFTER_COMPOSE])
def test_an_error_found_after_composition_is_one_line_naming_the_key_before_any_training(tmp_path, overrides, line):
    run_dir = tmp_path / "run"
    out = command([*overrides, "progress=false", f"hydra.run.dir={run_dir}"], tmp_path)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 1 and len(lines) == 1, out.stderr
    assert re.fullmatch(f"landscape-gym: error: {line}", lines[0]), lines[0]
    assert "Traceback" not in out.stderr + out.stdout
    assert not any((run_dir / name).exists() for name in ("tb", "checkpoints", "landscapes", "summary.json"))


def test_hydra_full_error_shows_the_traceback_of_an_error_found_when_the_env_is_made(tmp_path):
    out = command(["env=pendulum", "wrappers=[pd]", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path,
                  HYDRA_FULL_ERROR="1")
    assert out.returncode != 0 and "Traceback" in out.stderr and "`wrappers.pd`" in out.stderr, out.stderr


def run_app(monkeypatch, capsys, tmp_path: Path, error: BaseException, **env: str) -> tuple[int, str, Path]:
    """``landscape-gym`` in this process with its training replaced by ``raise error``: exit code, stderr, run dir."""
    import landscape_gym.cli.run as app

    def train(*args, **kwargs):
        raise error

    run_dir = tmp_path / "run"
    monkeypatch.setattr(app, "train", train)
    monkeypatch.setattr(sys, "argv", ["landscape-gym", "env=pendulum", "progress=false", f"hydra.run.dir={run_dir}"])
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    try:
        app.main()
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    return code, capsys.readouterr().err, run_dir


def test_a_folder_in_use_found_during_the_run_is_one_line(monkeypatch, capsys, tmp_path):
    from landscape_gym.cli.resume import ConfigError

    text = "`hydra.run.dir` /runs/a is in use by a live run: host h, pid 7"
    code, err, _ = run_app(monkeypatch, capsys, tmp_path, ConfigError(text))
    assert (code, err) == (1, f"landscape-gym: error: {text}\n")


def test_a_full_disk_during_the_run_is_one_line_naming_the_run_folder(monkeypatch, capsys, tmp_path):
    code, err, run_dir = run_app(monkeypatch, capsys, tmp_path, OSError(errno.ENOSPC, "No space left on device"))
    assert (code, err) == (1, f"landscape-gym: error: No space left on device (errno 28, ENOSPC) while writing into "
                              f"{run_dir}\n")


def test_a_refused_write_names_its_own_path(monkeypatch, capsys, tmp_path):
    error = PermissionError(errno.EACCES, "Permission denied", "/runs/a/tb/events")
    code, err, _ = run_app(monkeypatch, capsys, tmp_path, error)
    assert (code, err) == (1, "landscape-gym: error: [Errno 13] Permission denied: '/runs/a/tb/events'\n")


@pytest.mark.parametrize("error", [RuntimeError("a bug"), OSError(errno.EBADF, "Bad file descriptor"),
                                   AssertionError("an SB3 assert")], ids=["RuntimeError", "EBADF", "AssertionError"])
def test_an_unexpected_error_during_the_run_keeps_its_traceback(monkeypatch, capsys, tmp_path, error):
    code, err, _ = run_app(monkeypatch, capsys, tmp_path, error)
    assert code == 1 and "Traceback" in err and str(error.args[-1]) in err, err  # Hydra's run_and_report
    assert "landscape-gym: error:" not in err


def test_hydra_full_error_raises_a_user_error_of_the_run_as_it_is(monkeypatch, capsys, tmp_path):
    error = OSError(errno.ENOSPC, "No space left on device")
    with pytest.raises(OSError) as info:
        run_app(monkeypatch, capsys, tmp_path, error, HYDRA_FULL_ERROR="1")
    assert info.value is error


def test_a_file_system_error_names_its_path_or_the_folder():
    from landscape_gym.cli.console import file_system_message, refused_by_file_system

    assert refused_by_file_system(OSError(errno.EROFS, "Read-only file system"))
    assert not refused_by_file_system(OSError(errno.EBADF, "Bad file descriptor"))
    assert not refused_by_file_system(ValueError("not an OSError"))
    message = file_system_message(OSError(errno.EROFS, "Read-only file system"), "/ro/run")
    assert message == "Read-only file system (errno 30, EROFS) while writing into /ro/run"
    named = OSError(errno.ENOSPC, "No space left on device", "/d/x.npz")
    assert file_system_message(named, "/d") == str(named) and "/d/x.npz" in str(named)


# -- landscape-gym-slice, -lines, -report: a checkpoint of another algorithm or env, bad options, bad paths ------
def tiny_model(algo: str, env: str):
    import stable_baselines3
    import torch

    torch.set_num_threads(1)
    cls = getattr(stable_baselines3, algo)
    kwargs = {"n_steps": 8, **({"batch_size": 8} if algo == "PPO" else {})} if algo in ("PPO", "A2C") else \
        {"buffer_size": 64}
    return cls("MlpPolicy", env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[4]), **kwargs)


def snapshot_folder(folder: Path, model, algorithm: str) -> Path:
    from landscape_gym.callbacks.snapshot import save_snapshot, snapshot_document

    doc = snapshot_document(algorithm, 64, "Pendulum-v1", resolution=(3, 3), extent=1.0, normalization="filter",
                            bias="zero", seed=0, n_episodes=1, deterministic=True, max_steps=10)
    save_snapshot(folder, np.zeros(3), doc, model=model)
    return folder


@pytest.fixture(scope="module")
def pendulum_run(tmp_path_factory) -> Path:
    """A run folder of env=pendulum as the offline commands read it (``.hydra/``), with a PPO model of its env, an
    A2C model of its env and a PPO model of Gymnasium's Pendulum-v1 (another env: 3 observations, not 2)."""
    import gymnasium as gym

    import landscape_gym  # noqa: F401  (registers the pendulum)

    run = tmp_path_factory.mktemp("pendulum") / "run"
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text("{}\n")
    (run / ".hydra" / "overrides.yaml").write_text("- env=pendulum\n- horizon_s=1\n")
    env = gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=0.5)
    tiny_model("PPO", env).save(run / "model.zip")
    tiny_model("A2C", env).save(run / "a2c.zip")
    tiny_model("PPO", "Pendulum-v1").save(run / "other_env.zip")
    return run


@pytest.mark.parametrize("saved", ["A2C", "SAC", "TD3"])
def test_slice_refuses_a_snapshot_model_of_another_algorithm_naming_both(tmp_path, capsys, saved):
    folder = snapshot_folder(tmp_path / "step-000000064", tiny_model(saved, "Pendulum-v1"), "PPO")
    code, err = slice_main([str(folder), "--resolution", "3", "--no-progress"], capsys)
    assert code == 1 and err == (f"landscape-gym-slice: error: {folder / 'model.zip'} holds a model of {saved}, but "
                                 f"{folder / 'snapshot.json'} says PPO: give the model.zip saved with it, or correct "
                                 "the algorithm it names\n"), err


def test_slice_of_a_snapshot_records_the_algorithm_of_its_model(tmp_path, capsys):
    import json

    from landscape_gym.cli.slice import main
    from tests.conftest import run_command

    folder = snapshot_folder(tmp_path / "step-000000064", tiny_model("A2C", "Pendulum-v1"), "A2C")
    code, _, err = run_command(main, [str(folder), "--resolution", "3", "--no-progress", "--out", str(tmp_path / "o")],
                               capsys)
    assert code == 0, err
    meta = json.loads((tmp_path / "o" / "landscape.json").read_text())["metadata"]
    assert meta["algorithm"] == "A2C"


@pytest.mark.parametrize("algorithms, data", [
    (("PPO",), {"policy_class": {"__module__": "stable_baselines3.common.policies"}, "clip_range": 0.2,
                "n_epochs": 10, "n_steps": 2048, "gae_lambda": 0.95, "vf_coef": 0.5}),
    (("A2C",), {"policy_class": {"__module__": "stable_baselines3.common.policies"}, "n_steps": 5, "gae_lambda": 1.0,
                "vf_coef": 0.5}),
    (("SAC",), {"policy_class": {"__module__": "stable_baselines3.sac.policies"}, "target_entropy": -1.0}),
    (("TD3",), {"policy_class": {"__module__": "stable_baselines3.td3.policies"}, "policy_delay": 2,
                "target_noise_clip": 0.5}),
    (("DDPG", "TD3"), {"policy_class": {"__module__": "stable_baselines3.td3.policies"}, "policy_delay": 1,
                       "target_noise_clip": 0.0, "policy_kwargs": {"n_critics": 1}}),
    (("TQC",), {"policy_class": {"__module__": "sb3_contrib.tqc.policies"}, "target_entropy": -1.0,
                "top_quantiles_to_drop_per_net": 2}),
    ((), {"policy_class": {"__module__": "stable_baselines3.dqn.policies"}, "exploration_fraction": 0.1}),
])
def test_the_algorithm_of_a_saved_model_is_read_from_what_sb3_saved(algorithms, data):
    from landscape_gym.cli.algos import saved_algorithms

    assert saved_algorithms(data) == algorithms


@pytest.mark.parametrize("algo", ["PPO", "A2C", "SAC", "TD3", "DDPG"])
def test_every_algorithm_of_the_app_is_told_apart_in_its_own_model_zip(tmp_path, algo):
    from landscape_gym.cli.algos import saved_algorithms
    from landscape_gym.cli.slice import _saved_data

    tiny_model(algo, "Pendulum-v1").save(tmp_path / "model.zip")
    assert saved_algorithms(_saved_data(tmp_path / "model.zip"))[0] == algo


def test_slice_refuses_a_model_of_another_algorithm_in_a_run_folder(pendulum_run, capsys):
    path = pendulum_run / "a2c.zip"
    code, err = slice_main([str(path), "--resolution", "3", "--no-progress"], capsys)
    assert code == 1 and err == (f"landscape-gym-slice: error: {path} holds a model of A2C, but its run's config "
                                 f"({pendulum_run / '.hydra' / 'config.yaml'}: algo) says PPO: give the model.zip "
                                 "saved with it, or correct the algorithm it names\n"), err


def test_slice_refuses_a_checkpoint_of_another_env_naming_both(pendulum_run, capsys):
    path = pendulum_run / "other_env.zip"
    code, err = slice_main([str(path), "--resolution", "3", "--no-progress"], capsys)
    assert code == 1 and err.count("\n") == 1, err
    assert err.startswith(f"landscape-gym-slice: error: {path} is a model of an env with Box([-1. -1. -8.], "
                          "[1. 1. 8.], (3,), float32) observations and Box(-2.0, 2.0, (1,), float32) actions"), err
    assert "env.id=landscape_gym/InvertedPendulum-v0" in err and "(2,)" in err


def test_slice_refuses_an_env_override_its_model_was_not_trained_on(pendulum_run, capsys):
    path = pendulum_run / "model.zip"
    code, err = slice_main([str(path), "env=gym", "env.id=Pendulum-v1", "horizon_s=null", "--resolution", "3"], capsys)
    assert code == 1 and err.count("\n") == 1 and "with env=gym, env.id=Pendulum-v1, horizon_s=null" in err, err
    assert "is a model of an env with Box(-inf, inf, (2,), float64) observations" in err


def test_slice_refuses_an_out_folder_that_is_a_file_naming_it(pendulum_run, tmp_path, capsys):
    (tmp_path / "a_file").write_text("")
    code, err = slice_main([str(pendulum_run / "model.zip"), "--resolution", "3", "--no-progress", "--out",
                            str(tmp_path / "a_file")], capsys)
    assert code == 1 and err.count("\n") == 1 and err.startswith("landscape-gym-slice: error: "), err
    assert str(tmp_path / "a_file") in err and "Traceback" not in err


# (the command's main, argv, the whole line on stderr); the argv's {tmp} is a fresh folder with a file "a_file".
BAD_ARGUMENTS = [
    ("landscape_gym.cli.slice", [], "landscape-gym-slice: error: the following arguments are required: checkpoint "
                                  "(--help lists the options)"),
    ("landscape_gym.cli.slice", ["{tmp}/x.zip", "--resolution", "abc"],
     "landscape-gym-slice: error: argument --resolution: invalid int value: 'abc' (--help lists the options)"),
    ("landscape_gym.cli.slice", ["{tmp}/x.zip", "--plane", "sideways"],
     "landscape-gym-slice: error: argument --plane: invalid choice: 'sideways' (choose from 'random', 'hessian') "
     "(--help lists the options)"),
    ("landscape_gym.cli.slice", ["{tmp}/x.zip", "--normalisation", "unit"],
     "landscape-gym-slice: error: unrecognized arguments: --normalisation unit (did you mean --normalization?) "
     "(--help lists the options)"),
    ("landscape_gym.cli.slice", ["{tmp}/x.zip", "--resolutoin=5"],
     "landscape-gym-slice: error: unrecognized arguments: --resolutoin=5 (did you mean --resolution?) (--help lists "
     "the options)"),
    ("landscape_gym.cli.slice", ["{tmp}"], "landscape-gym-slice: error: {tmp} is a folder without a model.zip or "
                                         "trajectory.npz: give a model.zip, a trajectory.npz, a run folder or a "
                                         "snapshot folder (step-<N>/)"),
    ("landscape_gym.cli.slice", ["{tmp}/a_file"], "landscape-gym-slice: error: {tmp}/a_file: give an SB3 model .zip, "
                                                "a trajectory .npz or a snapshot folder"),
    ("landscape_gym.cli.lines", ["sideways"], "landscape-gym-lines: error: argument command: invalid choice: "
                                              "'sideways' (choose from 'interpolate', 'gradient') (--help lists the "
                                              "options)"),
    ("landscape_gym.cli.lines", ["interpolate", "{tmp}/a.zip"], "landscape-gym-lines interpolate: error: the following "
                                                                "arguments are required: b (--help lists the options)"),
    ("landscape_gym.cli.lines", ["gradient", "{tmp}/a.zip", "--n", "many"],
     "landscape-gym-lines gradient: error: argument --n: invalid int value: 'many' (--help lists the options)"),
    ("landscape_gym.cli.report", [],
     "landscape-gym-report: error: the following arguments are required: run_dir (--help lists the options)"),
    ("landscape_gym.cli.report", ["{tmp}/a_file"], "landscape-gym-report: error: `path` should be a folder. Received "
                                               "'{tmp}/a_file'"),
]


@pytest.mark.parametrize("module, argv, line", BAD_ARGUMENTS, ids=[f"{r[0].split('.')[-1]} {' '.join(r[1])}"
                                                                    for r in BAD_ARGUMENTS])
def test_a_bad_argument_of_the_other_commands_is_one_line_and_exit_1(tmp_path, capsys, module, argv, line):
    import importlib

    from tests.conftest import run_command

    (tmp_path / "a_file").write_text("")
    main = importlib.import_module(module).main
    code, out, err = run_command(main, [a.replace("{tmp}", str(tmp_path)) for a in argv], capsys)
    assert (code, err) == (1, line.replace("{tmp}", str(tmp_path)) + "\n"), err


def test_lines_refuses_a_second_checkpoint_of_another_algorithm(pendulum_run, capsys):
    from landscape_gym.cli.lines import main
    from tests.conftest import run_command

    a, b = pendulum_run / "model.zip", pendulum_run / "a2c.zip"
    code, _, err = run_command(main, ["interpolate", str(a), str(b), "--n", "3", "--no-progress"], capsys)
    assert (code, err) == (1, f"landscape-gym-lines: error: {b} holds a model of A2C, but the first checkpoint ({a}) "
                              "says PPO: give the model.zip saved with it, or correct the algorithm it names\n"), err


def test_report_refuses_an_output_inside_a_file_naming_it(tmp_path, capsys):
    from landscape_gym.cli.report import main
    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.grid.planes import random_plane
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    from tests.conftest import run_command

    f = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
    evaluate(f, random_plane(np.zeros(4), seed=0, normalization="unit"), extent=1.0, resolution=3).save(
        tmp_path / "run" / "final_landscape")
    (tmp_path / "a_file").write_text("")
    code, _, err = run_command(main, [str(tmp_path / "run"), "-o", str(tmp_path / "a_file" / "page.html")], capsys)
    assert code == 1 and err.count("\n") == 1 and err.startswith("landscape-gym-report: error: "), err
    assert str(tmp_path / "a_file") in err


def test_a_run_folder_hydra_cannot_make_is_one_line_naming_it(tmp_path):
    (tmp_path / "a_file").write_text("")
    out = command(["env=pendulum", f"hydra.run.dir={tmp_path / 'a_file' / 'run'}"], tmp_path)
    assert out.returncode == 1 and out.stderr == (
        f"landscape-gym: error: NotADirectoryError: [Errno 20] Not a directory: '{tmp_path / 'a_file' / 'run'}' "
        "(HYDRA_FULL_ERROR=1 shows the traceback)\n"), out.stderr


def test_a_traceback_of_hydra_is_one_line_only_for_a_path_and_as_it_is_for_anything_else(capsys):
    from landscape_gym.cli.console import one_line_compose_errors

    def hydra_fails(last_line: str) -> str:
        with pytest.raises(SystemExit), one_line_compose_errors("landscape-gym"):
            sys.stderr.write(f'Traceback (most recent call last):\n  File "hydra/core/utils.py", line 1\n{last_line}\n'
                             "\nSet the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace.\n")
            raise SystemExit(1)
        return capsys.readouterr().err

    os.environ.pop("HYDRA_FULL_ERROR", None)
    err = hydra_fails("PermissionError: [Errno 13] Permission denied: '/ro/run'")
    assert err == ("landscape-gym: error: PermissionError: [Errno 13] Permission denied: '/ro/run' (HYDRA_FULL_ERROR=1 "
                   "shows the traceback)\n")
    err = hydra_fails("KeyError: 'a bug in a callback'")
    assert err.startswith("Traceback (most recent call last):\n") and "KeyError: 'a bug in a callback'\n" in err


def test_slice_of_a_cmaes_run_folder_takes_its_trajectory(tmp_path, capsys):
    from landscape_gym.cli.slice import main
    from tests.conftest import run_command

    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text("{}\n")
    (run / ".hydra" / "overrides.yaml").write_text("- env=pendulum\n- algo=cmaes\n- horizon_s=1\n")
    np.savez(run / "trajectory.npz", x=np.linspace(-0.5, 0.5, 10), horizon_steps=10)
    code, out, err = run_command(main, [str(run), "--resolution", "3", "--no-progress"], capsys)
    assert code == 0 and (run / "offline_trajectory_r3" / "landscape.npz").exists(), err
