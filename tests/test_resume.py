"""Resuming a run: CMA-ES from its pickled state, the run folder's checkpoints, envs pickled with their state, and the
real command killed with SIGKILL after its first checkpoint and run again.

What must hold (and is exact here): a resumed run ends where the uninterrupted run with the same seed ends: the
same CMA-ES trajectory, history and curve; the same PPO/SAC parameters bit for bit (the checkpoint is taken at a
rollout start, with the envs' live state and the global random generators); slices written before the checkpoint
are kept, the TensorBoard run continues in its folder (``tb/ppo_1`` only), and a finished run is not trained again.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.cli.resume import ConfigError, RunFolder, drop_numbered_after, dumps_live, loads_live
from landscape_gym.cmaes import RunState, run_cmaes
from landscape_gym.objectives.base import Objective


class Rosenbrock(Objective):
    def __init__(self) -> None:
        super().__init__(dim=6, center=np.full(6, -1.0), sense="min", name="rosenbrock")

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2, axis=1)


@pytest.mark.parametrize("variant", ["full", "sep", "vkd"])
def test_cmaes_resumed_from_a_pickled_state_equals_the_uninterrupted_run(variant):
    kw = dict(sigma0=0.3, popsize=8, seed=3, variant=variant, max_generations=25, progress=False)
    full = run_cmaes(Rosenbrock(), **kw)
    saved: dict[int, bytes] = {}

    def checkpoint(state: RunState) -> None:
        saved[state.generation] = pickle.dumps(state)

    run_cmaes(Rosenbrock(), **{**kw, "max_generations": 9}, checkpoint=checkpoint)  # "killed" after 9
    resumed = run_cmaes(Rosenbrock(), **kw, resume=pickle.loads(saved[9]))  # a fresh objective, another call
    np.testing.assert_array_equal(resumed.xbest, full.xbest)
    np.testing.assert_array_equal(resumed.xmean, full.xmean)
    assert resumed.fbest == full.fbest and resumed.generations == full.generations == 25
    assert resumed.evaluations == full.evaluations == 200
    for key, values in full.history.items():
        np.testing.assert_array_equal(resumed.history[key], values, err_msg=key)
    assert sorted(saved) == list(range(1, 10))


def test_cmaes_resume_counts_simulated_steps_on_from_the_state():
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    def objective():
        return TrajectoryObjective("Pendulum-v1", horizon_steps=10, threads=1, seed=0)

    kw = dict(sigma0=0.5, popsize=6, seed=1, max_simulated_steps=600, progress=False)
    full = run_cmaes(objective(), **kw)
    states: list[bytes] = []
    run_cmaes(objective(), **{**kw, "max_simulated_steps": 240}, checkpoint=lambda s: states.append(pickle.dumps(s)))
    state = pickle.loads(states[-1])
    assert state.simulated_steps == 240 and state.generation == 4
    resumed = run_cmaes(objective(), **kw, resume=state)
    assert resumed.simulated_steps == full.simulated_steps == 600 and resumed.generations == full.generations == 10
    np.testing.assert_array_equal(resumed.xbest, full.xbest)
    np.testing.assert_array_equal(resumed.history["simulated_steps"], full.history["simulated_steps"])


def test_a_bad_resume_state_is_refused():
    with pytest.raises(TypeError, match="`resume` should be a RunState"):
        run_cmaes(Rosenbrock(), sigma0=0.3, max_generations=2, progress=False, resume={"generation": 3})


# -- the run folder ----------------------------------------------------------------------------------------------
def test_run_folder_saves_atomically_keeps_the_newest_and_finds_it(tmp_path):
    folder = RunFolder(tmp_path, {"seed": 0}, keep=1)
    assert folder.latest() is None
    folder.save(64, lambda d: (d / "a.bin").write_bytes(b"first"), {"kind": "test"})
    folder.save(128, lambda d: (d / "a.bin").write_bytes(b"second"), {"kind": "test"})
    path, state = folder.latest()
    assert (path.name, state["step"], state["kind"], state["config"]) == ("step-000000000128", 128, "test",
                                                                          {"seed": 0})
    assert (path / "a.bin").read_bytes() == b"second"
    assert sorted(p.name for p in folder.checkpoints.iterdir()) == ["latest.json", "step-000000000128"]

    def killed(d: Path) -> None:  # a write that dies half-way leaves the last checkpoint as it was
        (d / "a.bin").write_bytes(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        folder.save(192, killed, {})
    assert folder.latest()[0].name == "step-000000000128" and (folder.latest()[0] / "a.bin").read_bytes() == b"second"
    folder.save(256, lambda d: None, {})  # the next save clears the temporary folder the kill left
    assert not list(folder.checkpoints.glob(".*.tmp"))


def test_prepare_resumes_the_same_config_refuses_another_and_clears_when_starting_over(tmp_path):
    for name in ("tb/ppo_1/events", "landscapes/step-000000064/landscape.npz", "summary.json", "model.zip"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("old")
    (tmp_path / ".hydra").mkdir()
    (tmp_path / ".hydra" / "config.yaml").write_text("kept")
    assert RunFolder(tmp_path, {"seed": 0}).prepare(resume=True) is None  # no checkpoint: a killed early run
    # its outputs are gone, the config stays (and the lock this live run holds on the folder)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hydra", ".landscape-gym.lock", ".landscape-gym.owner.json"]
    folder = RunFolder(tmp_path, {"seed": 0, "algo": {"gamma": 0.99}})
    folder.save(64, lambda d: None, {})
    assert folder.prepare(resume=True)[1]["step"] == 64
    other = RunFolder(tmp_path, {"seed": 0, "algo": {"gamma": 0.9}})
    with pytest.raises(ConfigError, match=r"algo\.gamma: 0\.99 in the folder, 0\.9 now.*resume=false"):
        other.prepare(resume=True)
    assert other.prepare(resume=False) is None and not (tmp_path / "checkpoints").exists()


def test_drop_numbered_after_removes_what_came_after_the_checkpoint(tmp_path):
    for name in ("step-000000064", "step-000000128", "step-000000192"):
        (tmp_path / name).mkdir()
    (tmp_path / "generation-000012.npz").write_text("x")
    (tmp_path / "landscapes.npz").write_text("x")
    removed = drop_numbered_after(tmp_path, "step-", 128)
    assert [p.name for p in removed] == ["step-000000192"]
    assert [p.name for p in drop_numbered_after(tmp_path, "generation-", 11)] == ["generation-000012.npz"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["landscapes.npz", "step-000000064", "step-000000128"]


def test_a_mujoco_env_pickled_live_steps_on_as_the_original():
    import gymnasium as gym

    env = gym.make("Hopper-v5")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(7):
        env.step(rng.uniform(-1, 1, 3))
    live, fresh = loads_live(dumps_live(env)), pickle.loads(pickle.dumps(env))  # EzPickle: a fresh env
    actions = rng.uniform(-1, 1, (20, 3))
    ref = [env.step(a)[0] for a in actions]
    np.testing.assert_array_equal([live.step(a)[0] for a in actions], ref)
    assert env.unwrapped.data.time == live.unwrapped.data.time
    assert not np.array_equal(fresh.unwrapped.data.qpos, env.unwrapped.data.qpos)


# -- the real command, killed and run again -----------------------------------------------------------------------
TINY_PPO = ["env=pendulum", "horizon_s=2", "total_timesteps=512", "algo.n_steps=64", "algo.batch_size=32",
            "algo.n_epochs=2", "+algo.policy_kwargs.net_arch=[8]", "landscape.resolution=3", "landscape.slices=4",
            "landscape.final_resolution=5", "progress=false", "landscape.mode=sync"]
TINY_SAC = ["env=pendulum", "horizon_s=2", "total_timesteps=400", "algo=sac", "algo.learning_starts=50",
            "algo.batch_size=32", "algo.buffer_size=1000", "+algo.policy_kwargs.net_arch=[8]",
            "landscape.resolution=3", "landscape.slices=4", "landscape.final_resolution=3", "progress=false",
            "landscape.mode=sync"]
TINY_CMAES = ["env=pendulum", "horizon_s=2", "total_timesteps=4000", "algo=cmaes", "landscape.resolution=3",
              "landscape.slices=4", "landscape.final_resolution=3", "progress=false"]


def run(args: list[str], run_dir: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-m", "landscape_gym.cli.run", *args, f"hydra.run.dir={run_dir}"], cwd=cwd,
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return out


def run_and_kill(args: list[str], run_dir: Path, cwd: Path) -> int:
    """Start the command, SIGKILL it (with its children) right after its first checkpoint; that checkpoint's step."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-m", "landscape_gym.cli.run", *args, f"hydra.run.dir={run_dir}"], cwd=cwd,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    latest = run_dir / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 240
    while proc.poll() is None and not latest.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, "the run finished before its first checkpoint: give it a longer budget"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    return json.loads((run_dir / "checkpoints" / json.loads(latest.read_text())["folder"] / "state.json")
                      .read_text())["step"]


def scalar_steps(tb_dir: Path, tag: str) -> list[int]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tb_dir), size_guidance={"scalars": 0})
    acc.Reload()
    return [e.step for e in acc.Scalars(tag)] if tag in acc.Tags()["scalars"] else []


def assert_same_sb3_run(a: Path, b: Path, algo: str) -> None:
    import stable_baselines3
    import torch

    cls = getattr(stable_baselines3, algo)
    ma, mb = cls.load(a / "model.zip", device="cpu"), cls.load(b / "model.zip", device="cpu")
    sa, sb = ma.policy.state_dict(), mb.policy.state_dict()
    assert ma.num_timesteps == mb.num_timesteps and all(torch.equal(sa[k], sb[k]) for k in sa)
    for name in ("curve.npz", "final_landscape.npz"):
        za, zb = np.load(a / name), np.load(b / name)
        assert all(np.array_equal(za[k], zb[k], equal_nan=za[k].dtype.kind == "f") for k in za.files), name


@pytest.mark.slow
def test_a_killed_ppo_run_resumes_to_the_uninterrupted_run_bit_for_bit(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run(TINY_PPO, a, tmp_path)
    step = run_and_kill(TINY_PPO, b, tmp_path)
    assert 0 < step < 512
    kept = sorted((b / "landscapes").glob("step-*"))
    stamps = {p.name: (p / "landscape.npz").stat().st_mtime_ns for p in kept if (p / "landscape.npz").exists()}
    out = run(TINY_PPO, b, tmp_path)
    assert "resuming at step" in out.stdout and "resumed" in out.stdout
    assert_same_sb3_run(a, b, "PPO")
    assert sorted(p.name for p in (b / "landscapes").glob("step-*")) == sorted(
        p.name for p in (a / "landscapes").glob("step-*")) == [f"step-{s:09d}" for s in (0, 128, 256, 384, 512)]
    for name, stamp in stamps.items():  # written before the checkpoint: kept, not computed again
        if int(name.split("-")[1]) <= step:
            assert (b / "landscapes" / name / "landscape.npz").stat().st_mtime_ns == stamp, name
    assert [p.name for p in (b / "tb").iterdir()] == ["ppo_1"]  # the TensorBoard run continues, no ppo_2
    for tag in ("landscape/center_value", "train/value_loss", "charts/best_return"):
        assert scalar_steps(b / "tb" / "ppo_1", tag) == scalar_steps(a / "tb" / "ppo_1", tag), tag
    summary = json.loads((b / "summary.json").read_text())
    assert summary["resumed_from"] and summary["landscape_slices"] == 5  # the start slice and 4 by the cadence
    # A finished run is not trained again, nor its final slice computed again; resume=false starts over.
    final = (b / "final_landscape.npz").stat().st_mtime_ns
    again = run(TINY_PPO, b, tmp_path)
    assert "resuming at step 512" in again.stdout and (b / "final_landscape.npz").stat().st_mtime_ns == final
    run([*TINY_PPO, "resume=false"], b, tmp_path)
    assert json.loads((b / "summary.json").read_text())["resumed_from"] is None
    assert_same_sb3_run(a, b, "PPO")


@pytest.mark.slow
def test_a_killed_sac_run_resumes_with_its_replay_buffer_bit_for_bit(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run(TINY_SAC, a, tmp_path)
    step = run_and_kill(TINY_SAC, b, tmp_path)
    assert 0 < step < 400
    ckpt = b / "checkpoints" / json.loads((b / "checkpoints" / "latest.json").read_text())["folder"]
    assert {"model.zip", "replay_buffer.pkl", "env_state.pkl", "state.pkl"} <= {p.name for p in ckpt.iterdir()}
    run(TINY_SAC, b, tmp_path)
    assert_same_sb3_run(a, b, "SAC")
    assert [p.name for p in (b / "tb").iterdir()] == ["sac_1"]


@pytest.mark.slow
def test_a_killed_cmaes_run_resumes_to_the_uninterrupted_run(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run(TINY_CMAES, a, tmp_path)
    step = run_and_kill(TINY_CMAES, b, tmp_path)
    assert 0 < step < 4000
    run(TINY_CMAES, b, tmp_path)
    for name in ("trajectory.npz", "curve.npz", "final_landscape.npz"):
        za, zb = np.load(a / name), np.load(b / name)
        assert all(np.array_equal(za[k], zb[k], equal_nan=za[k].dtype.kind == "f") for k in za.files), name
    slices_a = sorted(p.name for p in (a / "landscapes").glob("generation-*"))
    assert slices_a and slices_a == sorted(p.name for p in (b / "landscapes").glob("generation-*"))
    assert scalar_steps(b / "tb" / "cmaes_1", "charts/best_return") == scalar_steps(a / "tb" / "cmaes_1",
                                                                                     "charts/best_return")
