"""Shared test set-up: every test runs torch on one thread.

torch's default thread count made PPO training 8x slower on the project's 2-core machines (the threads
contend for the cores with each other and with the other process of a test that spawns one).
"""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _one_torch_thread():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def wheel_site(tmp_path_factory):
    """The project built as a wheel and installed (without dependencies) into a folder of its own.

    Run Python with ``PYTHONPATH`` set to it to import the installed package instead of the source tree.
    """
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    root = tmp_path_factory.mktemp("wheel")
    wheels = root / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(repo)],
                   check=True, capture_output=True, text=True)
    (wheel,) = wheels.glob("landscape_gym-*.whl")
    site = root / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                   check=True, capture_output=True, text=True)
    return site
