"""Benchmark: what one slice of the SB3 LandscapeCallback costs as the policy grows, PPO on Hopper-v5 at 20 Hz.

For each ``--arch`` (default PPO ``net_arch`` [8], [64, 64] and [256, 256]; the same layers for the actor and the
critic) a PPO model trains with a :class:`~landscape_gym.callbacks.LandscapeCallback` in ``mode="async"`` that takes
one slice per ``learn()`` call: ``n_steps == every_timesteps``, an 11 x 11 grid, one deterministic episode of 100
control steps per point, early termination off (so every slice simulates the same 12,100 control steps and the
sizes differ only in the policy). The sizes take turns, one ``learn()`` each per round (``--rounds``), so all see
the same machine load; each ``learn()`` waits for its slice at the end (``wait_at_end=True``). Per size it prints
the best round of:

- ``thread``: the training thread's seconds for the slice, ``cb.thread_seconds`` less the worker's start
  (``cb.runner.start_seconds``, a one-off per ``learn()`` here, per run in a real one) and less any wait for a full
  queue (none here): the snapshot of the actor, ``actor_parameters.npy``, ``snapshot.json`` and ``model.zip``;
- ``slice``: the slice's evaluation seconds in the worker process (``cb.slice_seconds``);
- the snapshot's size on disk (the training thread's files) and the step folder's with the landscape files.

Usage: ``python scripts/bench_callback_cost.py`` (2-3 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

DEFAULT_ARCHS = ("8", "64,64", "256,256")
SNAPSHOT_FILES = ("actor_parameters.npy", "snapshot.json", "model.zip", "vecnormalize.pkl")


def _arch(text: str) -> list[int]:
    try:
        layers = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--arch should be comma-separated layer widths like 64,64, got {text!r}") from None
    if not layers or min(layers) < 1:
        raise argparse.ArgumentTypeError(f"--arch should be positive layer widths like 64,64, got {text!r}")
    return layers


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arch", type=_arch, nargs="+", default=[_arch(a) for a in DEFAULT_ARCHS],
                        help="PPO net_arch of each size, e.g. 8 64,64 256,256")
    parser.add_argument("--resolution", type=int, default=11, help="grid points per axis (>= 3)")
    parser.add_argument("--horizon", type=int, default=100, help="control steps per episode")
    parser.add_argument("--every", type=int, default=512, help="training steps per slice (PPO's n_steps)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; each size keeps its best")
    args = parser.parse_args(argv)
    for name in ("horizon", "every", "rounds"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} should be at least 1, got {getattr(args, name)}")
    if args.resolution < 3:
        parser.error(f"--resolution should be at least 3, got {args.resolution}")
    return args


@dataclass
class Size:
    """One policy size: its model, its callback and its best per-slice numbers."""

    arch: list[int]
    model: Any
    callback: Any
    best: dict[str, float] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return "[" + ", ".join(map(str, self.arch)) + "]"

    def counters(self) -> dict[str, float]:
        cb = self.callback
        return {"thread": cb.thread_seconds, "start": cb.runner.start_seconds, "wait": cb.wait_seconds,
                "slice": cb.slice_seconds, "slices": len(cb.snapshots)}

    def one_slice(self, every: int) -> None:
        """One ``learn()`` of ``every`` steps: one slice, waited for; keeps the best of each per-slice number."""
        before = self.counters()
        self.model.learn(every, callback=self.callback, reset_num_timesteps=False)
        after = self.counters()
        d = {k: after[k] - before[k] for k in after}
        if d["slices"] != 1:
            raise RuntimeError(f"{self.name}: expected one slice per learn(), got {d['slices']:.0f}; "
                               f"skipped {self.callback.faults.by_reason}")
        measured = {"thread": d["thread"] - d["start"] - d["wait"], "start": d["start"], "wait": d["wait"],
                    "slice": d["slice"]}
        for k, v in measured.items():
            self.best[k] = min(self.best.get(k, float("inf")), v)


def _factory(horizon: int) -> Any:
    from bench_envs import hopper

    return hopper(horizon, fixed_start=False)


def _size(arch: list[int], args: argparse.Namespace, root: Path) -> Size:
    from stable_baselines3 import PPO

    from landscape_gym.callbacks import LandscapeCallback

    env = _factory(args.horizon)
    model = PPO("MlpPolicy", env(), n_steps=args.every, batch_size=min(64, args.every), n_epochs=1, seed=0,
                device="cpu", policy_kwargs={"net_arch": arch})
    folder = root / "x".join(map(str, arch))
    # One slice per learn() of `every` steps, the end slice: no start slice, which would be a second one.
    cb = LandscapeCallback(env, every_timesteps=args.every, resolution=args.resolution, max_steps=args.horizon,
                           mode="async", wait_at_end=True, log_dir=folder / "tb", save_dir=folder / "landscapes",
                           at_start=False)
    return Size(arch=arch, model=model, callback=cb)


def _sizes_on_disk(folder: Path) -> tuple[float, float]:
    """Mean bytes of a step folder's snapshot files and of the whole folder (with the landscape files)."""
    steps = sorted(p for p in folder.glob("step-*") if p.is_dir())
    snap = [sum((p / f).stat().st_size for f in SNAPSHOT_FILES if (p / f).exists()) for p in steps]
    total = [sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) for p in steps]
    return sum(snap) / max(len(snap), 1), sum(total) / max(len(total), 1)


def _report(sizes: list[Size], args: argparse.Namespace, load0: tuple[float, ...], load1: tuple[float, ...]) -> None:
    points = args.resolution**2
    print(f"PPO on Hopper-v5 at 20 Hz, LandscapeCallback mode='async': {args.resolution}x{args.resolution} grid, "
          f"1 episode of {args.horizon} control steps per point ({points * args.horizon:,} steps per slice), "
          f"termination off; {os.cpu_count()} cores; best of {args.rounds} interleaved rounds")
    print("load average (1, 5, 15 min) before: " + " ".join(f"{x:.2f}" for x in load0)
          + ", after: " + " ".join(f"{x:.2f}" for x in load1))
    print(f"{'net_arch':<12} {'d (actor)':>10} {'thread s/slice':>15} {'slice s (worker)':>17} "
          f"{'snapshot':>10} {'with landscape':>15} {'worker start':>13}")
    for s in sizes:
        snap, total = _sizes_on_disk(Path(s.callback.save_dir))
        print(f"{s.name:<12} {s.callback.objective.dim:>10,} {s.best['thread']:>15.4f} {s.best['slice']:>17.3f} "
              f"{snap / 1024:>7.1f} KB {total / 1024:>12.1f} KB {s.best['start']:>11.3f} s")
    print("thread s/slice: the training thread's seconds per slice (the snapshot and its files, model.zip "
          "included), without the worker's start and queue waits (waits here: "
          + ", ".join(f"{s.best['wait']:.3f} s" for s in sizes) + "); slice s: the worker's evaluation seconds")


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    from landscape_gym.common.threads import pin_threads

    pin_threads(1)  # one torch/BLAS thread: the worker process takes the other core
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        sizes = [_size(arch, args, Path(tmp)) for arch in args.arch]
        try:
            for _ in range(args.rounds):
                for s in sizes:
                    s.one_slice(args.every)
            load1 = os.getloadavg()
            _report(sizes, args, load0, load1)
        finally:
            for s in sizes:
                s.callback.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
