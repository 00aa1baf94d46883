"""A checkpoint of an async run never waits for the landscape worker: the slices in flight go into it and are taken
again on resume.

What must hold (and is exact here): the checkpoint is written at the first rollout start after its interval
whatever the worker is doing; the callback's ``state_dict`` holds the jobs in flight and a callback loaded with it
takes them again, first, to the same values; a run SIGKILLed after its checkpoint (with the worker's slices in
flight, and after the worker wrote one of them) resumes to the uninterrupted run bit for bit: the final parameters,
every slice's values and the history, with each ``landscape/*`` TensorBoard step once.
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

from landscape_gym.callbacks.background import WORKER_EVENTS_SUFFIX
from landscape_gym.cli.resume import trim_event_files
from tests.test_resume import TINY_PPO, assert_same_sb3_run, run, scalar_steps

# Eight slices due (every 64 steps) in the background worker, a checkpoint every 128 steps (every other rollout).
ASYNC_PPO = [*[a for a in TINY_PPO if not a.startswith("landscape.mode=")], "landscape.mode=async",
             "landscape.slices=8", "checkpoint_every=128"]
# The start slice (step 0); at step 64 PPO has not updated yet (a duplicate of step 0, skipped); then every 64
# steps, the last one (512) being the end slice, taken after the last update.
SLICE_STEPS = [0, *range(128, 513, 64)]


def _events(folder: Path, suffix: str = "") -> dict[str, list[int]]:
    """Steps per scalar tag of the event files in ``folder`` whose name ends with ``suffix``, read one by one."""
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader

    out: dict[str, list[int]] = {}
    for path in sorted(folder.glob("events.out.tfevents.*")):
        if not path.name.endswith(suffix):
            continue
        for event in EventFileLoader(str(path)).Load():
            for value in event.summary.value:
                out.setdefault(value.tag, []).append(int(event.step))
    return out


def test_trim_event_files_drops_what_came_after_the_checkpoint_and_the_workers_redone_slices(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    main = SummaryWriter(str(tmp_path))
    worker = SummaryWriter(str(tmp_path), filename_suffix=WORKER_EVENTS_SUFFIX)
    for step in range(10):
        main.add_scalar("train/loss", float(step), step)
        worker.add_scalar("landscape/center_value", -float(step), step)
    main.close()
    worker.close()
    checkpoint, redo = 6, 4  # the slices from step 4 on were in flight at the checkpoint at step 6
    removed = trim_event_files(tmp_path, checkpoint, worker_from=redo)
    assert removed == (9 - checkpoint) + (9 - redo + 1)
    assert _events(tmp_path)["train/loss"] == list(range(checkpoint + 1))
    assert _events(tmp_path, WORKER_EVENTS_SUFFIX)["landscape/center_value"] == list(range(redo))
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert trim_event_files(tmp_path, checkpoint, worker_from=redo) == 0  # trimmed files are left as they are


def test_a_callback_given_a_state_with_slices_in_flight_takes_them_again_to_the_same_values(tmp_path):
    """The state taken right after a slice is queued (the worker cannot have answered) holds that job; a new
    callback loaded with it takes it first, to the values the first callback's worker found for it."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from landscape_gym.callbacks import LandscapeCallback

    torch.set_num_threads(1)
    options = dict(every_timesteps=64, resolution=3, max_steps=20, log_dir=tmp_path, save_model=False,
                   at_start=False)
    first = LandscapeCallback("Pendulum-v1", **options, wait_at_end=False)
    states: dict[int, bytes] = {}

    class Grab(BaseCallback):  # after the landscape callback queued its end slice (step 128), before it is answered
        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            states[128] = pickle.dumps(first.state_dict())

    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8]))
    model.learn(128, callback=[first, Grab()])
    first.close()  # its worker answers the slice in flight
    state = pickle.loads(states[128])
    assert [job["step"] for job in state["in_flight"]][-1] == 128  # queued, not answered yet
    done_before = state["history"].get("timesteps", [])
    assert 128.0 not in done_before
    reference = {int(t): v for t, v in zip(first.history["timesteps"], first.history["center_value"], strict=True)}

    second = LandscapeCallback("Pendulum-v1", **options)
    second.load_state_dict(state)
    model.learn(64, callback=second, reset_num_timesteps=False)
    assert second.history["timesteps"] == [64.0, 128.0, 192.0]  # the one in flight again, then the next
    redone = dict(zip(second.history["timesteps"], second.history["center_value"], strict=True))
    assert redone[128.0] == reference[128] and redone[64.0] == reference[64]
    saved = np.load(second.save_dir / "landscapes.npz")
    np.testing.assert_array_equal(saved["timesteps"], [64.0, 128.0, 192.0])
    assert [p.name for p in second.snapshots] == ["step-000000064", "step-000000128", "step-000000192"]


def _worker_steps(run_dir: Path) -> list[int]:
    """The steps of the slices the landscape worker wrote to TensorBoard so far."""
    folder = run_dir / "tb" / "ppo_1"
    return _events(folder, WORKER_EVENTS_SUFFIX).get("landscape/center_value", []) if folder.is_dir() else []


def _kill_after(args: list[str], run_dir: Path, cwd: Path, wait_for_worker: bool) -> tuple[int, list[int], list[int]]:
    """Start the command; SIGKILL it (with its worker) after its first checkpoint, and with ``wait_for_worker`` once
    the worker wrote a slice to TensorBoard. Returns the step of the checkpoint it left, the steps of the slices in
    flight in it, and the steps the worker had written."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-m", "landscape_gym.cli.run", *args, f"hydra.run.dir={run_dir}"], cwd=cwd,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    latest = run_dir / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline and not (
            latest.exists() and (not wait_for_worker or _worker_steps(run_dir))):
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before the kill: give it a longer budget"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    written = _worker_steps(run_dir)
    ckpt = run_dir / "checkpoints" / json.loads(latest.read_text())["folder"]
    step = json.loads((ckpt / "state.json").read_text())["step"]
    extra = pickle.loads((ckpt / "state.pkl").read_bytes())
    return step, [job["step"] for job in extra["callbacks"]["landscape"]["in_flight"]], written


def _hparams_tags(folder: Path) -> set[str]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(folder))
    acc.Reload()
    try:
        return set(acc.PluginTagToContent("hparams"))
    except KeyError:  # no HParams entry at all
        return set()


def _assert_same_slices(a: Path, b: Path) -> None:
    from landscape_gym.runs.data import load_run

    ra, rb = load_run(a), load_run(b)
    assert rb.steps.tolist() == ra.steps.tolist() == SLICE_STEPS
    for sa, sb in zip(ra.snapshots, rb.snapshots, strict=True):
        np.testing.assert_array_equal(sb.landscape.values, sa.landscape.values, err_msg=str(sb.path))
    ha, hb = np.load(a / "landscapes" / "landscapes.npz"), np.load(b / "landscapes" / "landscapes.npz")
    assert sorted(ha.files) == sorted(hb.files)
    for key in ha.files:  # every value but the clock's (seconds a slice took)
        if "seconds" not in key:
            np.testing.assert_array_equal(hb[key], ha[key], err_msg=key)
    tb_a, tb_b = a / "tb" / "ppo_1", b / "tb" / "ppo_1"
    for tag in ("landscape/center_value", "landscape/best_value"):  # each step once: none missing, none twice
        assert scalar_steps(tb_b, tag) == scalar_steps(tb_a, tag) == SLICE_STEPS, tag
        assert sorted(_events(tb_b)[tag]) == SLICE_STEPS, tag  # every event file, read raw (no reader's purge)
    for tag in ("train/value_loss", "charts/best_return"):
        assert scalar_steps(tb_b, tag) == scalar_steps(tb_a, tag), tag
        assert sorted(_events(tb_b)[tag]) == sorted(_events(tb_a)[tag]), tag
    # the HParams entry, in the run's hparams/ folder: written once a worker surely wrote it, or again
    assert "_hparams_/session_start_info" in _hparams_tags(tb_b / "hparams")
    for tag, series in ra.scalars.items():
        if tag.startswith("landscape/") and "seconds" not in tag:
            np.testing.assert_array_equal(rb.scalars[tag].steps, series.steps, err_msg=tag)
            np.testing.assert_array_equal(rb.scalars[tag].values, series.values, err_msg=tag)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    """The async run without a kill (one for both kills below)."""
    root = tmp_path_factory.mktemp("uninterrupted")
    run(ASYNC_PPO, root / "a", root)
    return root / "a"


@pytest.mark.slow
@pytest.mark.parametrize("kill", ["at_the_checkpoint", "after_the_worker_wrote_a_slice_in_flight"])
def test_a_killed_async_run_resumes_from_its_first_checkpoint_bit_for_bit(tmp_path, kill, uninterrupted):
    a, b = uninterrupted, tmp_path / "b"
    step, in_flight, written = _kill_after(ASYNC_PPO, b, tmp_path, wait_for_worker=kill != "at_the_checkpoint")
    if kill == "at_the_checkpoint":
        # The first interval's checkpoint, not held back: the slice queued at step 128, just before that rollout
        # start, cannot have been answered (answers are collected at steps), and it is in the checkpoint.
        assert step == 128 and in_flight and in_flight[-1] == 128
    else:
        # The worker wrote a slice after the checkpoint that holds it in flight: taken again on resume, the old
        # copy of its TensorBoard events is removed, not shown twice.
        assert 128 <= step < 512 and set(in_flight) & set(written), (step, in_flight, written)
    out = run(ASYNC_PPO, b, tmp_path)
    assert "resuming at step" in out.stdout
    assert_same_sb3_run(a, b, "PPO")
    _assert_same_slices(a, b)
    assert [p.name for p in (b / "tb").iterdir()] == ["ppo_1"]
    assert json.loads((b / "summary.json").read_text())["landscape_slices"] == len(SLICE_STEPS)
