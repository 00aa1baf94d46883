"""Objectives whose physics threads were started in the parent still work in forked worker processes."""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import numpy as np
    from landscape_gym.grid.planes import random_plane
    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    f = TrajectoryObjective("Hopper-v5", horizon_steps=10, control_hz=20, threads=2)
    plane = random_plane(f.center, seed=0)
    a = evaluate(f, plane, 0.5, 3, batch_size=3)  # starts the mujoco.rollout thread pool here
    b = evaluate(f, plane, 0.5, 3, batch_size=3, backend="processes", workers=2)
    np.testing.assert_allclose(b.values, a.values, rtol=0, atol=1e-9)
    print("ok")
""")


def test_trajectory_fast_path_after_fork():
    # In a subprocess with a timeout: the failure mode is a worker waiting forever on its parent's threads.
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]
