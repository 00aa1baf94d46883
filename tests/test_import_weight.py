"""``import landscape_gym`` stays light: it, the foundations and the core readers load no heavy library.

torch, Stable-Baselines3, Hydra, TensorBoard, pycma and MuJoCo are imported inside the functions that use them
(docs/architecture.md), so a user who only reads a saved landscape or draws a figure pays for none of them.
Each check runs in a fresh interpreter, since this test process has long imported them all.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Heavy libraries that `import landscape_gym` and the light modules must not load.
HEAVY: tuple[str, ...] = ("torch", "stable_baselines3", "hydra", "tensorboard", "cma", "mujoco")
LIGHT_MODULES: tuple[str, ...] = (
    "landscape_gym",
    "landscape_gym.common.validation",
    "landscape_gym.common.threads",
    "landscape_gym.common.deprecation",
    "landscape_gym.objectives.base",
    "landscape_gym.grid",
    "landscape_gym.grid.planes",
    "landscape_gym.grid.landscape",
    "landscape_gym.analysis",
    "landscape_gym.plotting",
    "landscape_gym.plotting.color_scale",
    "landscape_gym.runs",
    "landscape_gym.runs.data",
    "landscape_gym.objectives.splines",
    "landscape_gym.grid.execution",
)


@pytest.mark.parametrize("module", LIGHT_MODULES)
def test_importing_stays_light(module):
    code = (f"import sys, json; import {module}; "
            f"print(json.dumps(sorted(m for m in {list(HEAVY)!r} if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120,
                         check=False)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert not loaded, (f"`import {module}` loads {loaded} (rule 5: torch, SB3, hydra, tensorboard, cma and mujoco "
                        "are imported inside the functions that use them)")
