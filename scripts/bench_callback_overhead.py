"""Wall-clock overhead of LandscapeCallback on PPO Hopper-v5: the same run with and without it, side by side.

    python scripts/bench_callback_overhead.py               # ~5 minutes on 2 cores: 60k steps, one slice
    python scripts/bench_callback_overhead.py --long        # 1M steps, the default cadence (hours)
    python scripts/bench_callback_overhead.py --timesteps 200000 --every 50000

Both runs use the same seed and the callback's defaults (11 x 11 grid, extent 1, one deterministic episode,
filter normalization, ``max_overhead=0.1``) unless overridden; the script prints the wall-clock and the CPU
time of both runs and their ratios, the time the callback itself measured, and checks that the final
parameters are bit-identical. Everything runs single-threaded, so the CPU-time ratio is the overhead even on a
machine shared with other work (where wall-clock times mostly measure the neighbours).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
import torch
from landscape_gym.callbacks import LandscapeCallback
from stable_baselines3 import PPO

from landscape_gym.execution import pin_threads


def train(timesteps: int, seed: int, callback: LandscapeCallback | None, log_dir: str
          ) -> tuple[float, float, PPO]:
    """Wall-clock seconds, CPU seconds of this process, and the trained model."""
    model = PPO("MlpPolicy", "Hopper-v5", seed=seed, device="cpu", tensorboard_log=log_dir)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(timesteps, callback=callback)
    return time.perf_counter() - t0, time.process_time() - c0, model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=60_000, help="training steps per run")
    parser.add_argument("--every", type=int, default=None, help="callback cadence (default: the callback's)")
    parser.add_argument("--resolution", type=int, default=None, help="grid points per axis (default: the callback's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--long", action="store_true", help="1M timesteps (overrides --timesteps)")
    args = parser.parse_args()
    timesteps = 1_000_000 if args.long else args.timesteps
    # One thread: torch's default thread count made PPO 8x slower on this project's 2-core machines.
    pin_threads(1)

    options = {k: v for k, v in (("every_timesteps", args.every), ("resolution", args.resolution)) if v is not None}
    with tempfile.TemporaryDirectory() as tmp:
        plain_s, plain_cpu, plain = train(timesteps, args.seed, None, f"{tmp}/plain")
        callback = LandscapeCallback("Hopper-v5", **options)
        logged_s, logged_cpu, logged = train(timesteps, args.seed, callback, f"{tmp}/logged")
    identical = all(torch.equal(a, b) for a, b in zip(plain.policy.state_dict().values(),
                                                       logged.policy.state_dict().values(), strict=True))
    slices = callback.history.get("timesteps", [])
    print(f"PPO Hopper-v5, {timesteps} timesteps, seed {args.seed}")
    print(f"  without callback: {plain_s:8.1f} s wall, {plain_cpu:8.1f} s CPU")
    print(f"  with callback:    {logged_s:8.1f} s wall, {logged_cpu:8.1f} s CPU  ({len(slices)} slices at "
          f"{[int(s) for s in slices]}, {callback.skipped} skipped by max_overhead)")
    print(f"  landscape time measured by the callback: {callback.eval_seconds_total:.1f} s "
          f"({callback.eval_seconds_total / max(logged_s - callback.eval_seconds_total, 1e-9):.1%} of training)")
    if slices:
        print(f"  per slice: {np.round(callback.history['eval_seconds'], 1).tolist()} s")
    print(f"  CPU-time ratio with/without:  {logged_cpu / plain_cpu:.3f}  (overhead {logged_cpu / plain_cpu - 1:+.1%})")
    print(f"  wall-time ratio with/without: {logged_s / plain_s:.3f}  (overhead {logged_s / plain_s - 1:+.1%})")
    print(f"  final parameters bit-identical: {identical}")


if __name__ == "__main__":
    main()
