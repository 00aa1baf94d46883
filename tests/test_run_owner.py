"""A run folder has one live owner: a second writer is refused with the folder and the holder named (or, by
``folder_in_use="subfolder"``, writes into its own sub-folder), and a holder that was SIGKILLed blocks nothing.

Processes here are real ones, started at once; the gate files only hold the winner in its run until the other one
has tried the folder, so that the two runs overlap whatever the machine's load.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.callbacks.run_folder import FolderInUseError, FolderOwner, claim_folder
from landscape_gym.cli.resume import ConfigError, RunFolder

HOLD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from landscape_gym.cli.resume import RunFolder
    from landscape_gym.callbacks.run_folder import FolderOwner
    folder, kind = Path(sys.argv[1]), sys.argv[2]
    if kind == "run":
        held = RunFolder(folder, {"seed": 0})
        held.prepare(resume=True)
    else:
        held = FolderOwner(folder, "holder").acquire()  # kept: a lock object that is collected lets go
    (folder.parent / "ready").write_text("1")
    time.sleep(600)
""")

TRAIN = textwrap.dedent("""
    import os, sys, time
    from pathlib import Path
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from landscape_gym.callbacks import LandscapeCallback

    torch.set_num_threads(1)
    log_dir, gate, folder_in_use, seed = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=10, log_dir=log_dir,
                           mode="sync", save_model=False, folder_in_use=folder_in_use)

    class Hold(BaseCallback):  # the landscape callback owns its folders now: wait for the test's go
        def _on_training_start(self):
            (gate / f"claimed-{os.getpid()}").write_text(str(cb.run_dir))
            while not (gate / "go").exists():
                time.sleep(0.02)

        def _on_step(self):
            return True

    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=64, n_epochs=1, seed=seed, device="cpu",
                policy_kwargs=dict(net_arch=[8]))
    model.learn(128, callback=[cb, Hold()])
""")


def _start(code: str, *args: object) -> subprocess.Popen:
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-c", code, *map(str, args)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(condition, procs: list[subprocess.Popen], what: str) -> None:
    deadline = time.monotonic() + 240
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def _holder(tmp_path: Path, kind: str) -> tuple[subprocess.Popen, Path]:
    folder = tmp_path / "run"
    proc = _start(HOLD, folder, kind)
    _wait_for(lambda: (tmp_path / "ready").exists() or proc.poll() is not None, [proc], "the holder")
    assert proc.poll() is None, proc.stderr.read()
    return proc, folder


def _kill(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    proc.stdout.close()
    proc.stderr.close()


def test_a_folder_held_by_a_live_process_is_refused_naming_it_and_the_holder_and_a_killed_one_blocks_nothing(
        tmp_path):
    proc, folder = _holder(tmp_path, "owner")
    try:
        with pytest.raises(FolderInUseError) as err:
            claim_folder(folder, "LandscapeCallback")
        message = str(err.value)
        assert str(folder) in message and f"pid {proc.pid} on host {socket.gethostname()}" in message
        assert "folder_in_use='subfolder'" in message
        sub = claim_folder(folder, "LandscapeCallback", "subfolder")  # the explicit option: a sub-folder of it
        assert sub.folder == folder / "run-2" and sub.held
        sub.release()
    finally:
        _kill(proc)
    owner = claim_folder(folder, "LandscapeCallback")  # the killed holder's lock went with its process
    assert owner.folder == folder and owner.held
    assert f"pid {os.getpid()} on host" in owner.holder()  # the dead holder's name is replaced by ours
    with pytest.raises(FolderInUseError):  # one owner in a process too: two callbacks may not share a folder
        FolderOwner(folder, "another callback").acquire()
    owner.release()
    assert FolderOwner(folder, "next run").acquire().held  # given back: the next run takes it


def test_a_run_folder_of_the_command_has_one_live_run_and_a_killed_runs_checkpoint_still_resumes(tmp_path):
    folder = tmp_path / "run"
    RunFolder(folder, {"seed": 0}).save(64, lambda d: (d / "a.bin").write_bytes(b"x"), {"kind": "test"})
    proc, _ = _holder(tmp_path, "run")
    try:
        with pytest.raises(ConfigError, match=rf"`hydra.run.dir` {re.escape(str(folder))} is in use by a live run: "
                                              rf"pid {proc.pid} "):
            RunFolder(folder, {"seed": 0}).prepare(resume=True)
        assert (folder / "checkpoints" / "latest.json").exists()  # refused before anything was cleared
    finally:
        _kill(proc)
    mine = RunFolder(folder, {"seed": 0})
    found = mine.prepare(resume=True)  # the holder was killed: its lock is gone, its checkpoint resumes
    assert found is not None and found[1]["step"] == 64
    assert RunFolder(folder, {"seed": 0}).prepare(resume=True)[1]["step"] == 64  # the same process: its own folder
    mine.release()


def _two_runs_at_once(tmp_path: Path, folder_in_use: str) -> tuple[list[subprocess.Popen], Path, Path]:
    log_dir, gate = tmp_path / "tb", tmp_path / "gate"
    gate.mkdir()
    procs = [_start(TRAIN, log_dir, gate, folder_in_use, seed) for seed in (0, 1)]  # two seeds, one log_dir
    claimed = lambda: sorted(gate.glob("claimed-*"))  # noqa: E731
    if folder_in_use == "raise":  # one owns the folder; the other has failed at learn()
        _wait_for(lambda: len(claimed()) == 1 and any(p.poll() is not None for p in procs), procs, "one refusal")
    else:
        _wait_for(lambda: len(claimed()) == 2 or any(p.poll() is not None for p in procs), procs, "two claims")
    (gate / "go").write_text("1")
    for p in procs:
        p.wait(timeout=300)
    return procs, log_dir, gate


def _slice_steps(folder: Path) -> list[int]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(folder), size_guidance={"scalars": 0})
    acc.Reload()
    return [e.step for e in acc.Scalars("landscape/center_value")]


@pytest.mark.slow
def test_two_runs_started_at_once_on_one_log_dir_the_second_gets_an_error_naming_the_folder_and_the_holder(tmp_path):
    procs, log_dir, gate = _two_runs_at_once(tmp_path, "raise")
    (winner_file,) = gate.glob("claimed-*")
    winner_pid = int(winner_file.name.split("-")[1])
    winner = next(p for p in procs if p.pid == winner_pid)
    loser = next(p for p in procs if p.pid != winner_pid)
    err = loser.stderr.read()
    assert winner.returncode == 0, winner.stderr.read()[-3000:]
    assert loser.returncode == 1
    assert "FolderInUseError" in err and str(log_dir) in err, err[-3000:]
    assert f"pid {winner_pid} on host {socket.gethostname()}" in err
    # The winner's folder holds one run: its snapshots, its history and each TensorBoard step once.
    assert sorted(p.name for p in (log_dir / "landscapes").glob("step-*")) == ["step-000000000", "step-000000128"]
    np.testing.assert_array_equal(np.load(log_dir / "landscapes" / "landscapes.npz")["timesteps"], [0.0, 128.0])
    assert _slice_steps(log_dir) == [0, 128]
    for p in procs:
        p.stdout.close()
        p.stderr.close()


@pytest.mark.slow
def test_with_folder_in_use_subfolder_the_second_run_writes_into_its_own_sub_folder(tmp_path):
    procs, log_dir, gate = _two_runs_at_once(tmp_path, "subfolder")
    for p in procs:
        assert p.returncode == 0, p.stderr.read()[-3000:]
        p.stdout.close()
        p.stderr.close()
    folders = sorted(Path(f.read_text()) for f in gate.glob("claimed-*"))
    assert folders == [log_dir, log_dir / "run-2"]
    histories = []
    for folder in folders:  # each run on its own: its snapshots, its history, its TensorBoard steps once
        assert sorted(p.name for p in (folder / "landscapes").glob("step-*")) == ["step-000000000", "step-000000128"]
        history = np.load(folder / "landscapes" / "landscapes.npz")
        np.testing.assert_array_equal(history["timesteps"], [0.0, 128.0])
        histories.append(history["center_value"])
        assert _slice_steps(folder) == [0, 128]
    assert not np.array_equal(histories[0], histories[1])  # two seeds: two runs, neither overwrote the other
