"""Both install modes expose the top-level callbacks/ folder as landscape_gym.callbacks."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

PROBE = "import landscape_gym, landscape_gym.callbacks as c; print(landscape_gym.__file__); print(c.__file__)"


def test_editable_or_source_install_imports_callbacks():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, cwd="/")
    pkg, cb = out.stdout.split()
    assert Path(cb).name == "__init__.py"
    assert Path(cb).parent.name == "callbacks"  # the top-level folder, mapped by package-dir


@pytest.mark.slow
def test_wheel_install_imports_callbacks(tmp_path, wheel_site):
    site = wheel_site
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, cwd=tmp_path,
                         env=env)
    pkg, cb = out.stdout.split()
    assert Path(pkg).is_relative_to(site), pkg
    assert Path(cb) == site / "landscape_gym" / "callbacks" / "__init__.py"
