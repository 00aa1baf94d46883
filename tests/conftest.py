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
def wheel_file(tmp_path_factory):
    """The project built as a wheel (``pip wheel``, no dependencies), once per session, from a copy of the
    checkout's files that git does not ignore (``scripts/check_wheel.py``'s ``tracked_copy``), so that the build
    writes no ``egg-info`` or ``build/`` into the checkout."""
    import importlib.util
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("check_wheel", repo / "scripts" / "check_wheel.py")
    check_wheel = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(check_wheel)
    source = check_wheel.tracked_copy(tmp_path_factory.mktemp("source"))
    wheels = tmp_path_factory.mktemp("wheels")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(source)],
                   check=True, capture_output=True, text=True)
    (wheel,) = wheels.glob("landscape_gym-*.whl")
    return wheel


@pytest.fixture(scope="session")
def wheel_site(tmp_path_factory, wheel_file):
    """The wheel installed (without dependencies) into a folder of its own.

    Run Python with ``PYTHONPATH`` set to it to import the installed package instead of the source tree.
    """
    import subprocess
    import sys

    site = tmp_path_factory.mktemp("wheel") / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel_file)],
                   check=True, capture_output=True, text=True)
    return site


@pytest.fixture
def compose_config():
    """Hydra's ``compose`` on the package's configs (the structured configs registered), cleared afterwards."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from landscape_gym.cli.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="landscape_gym.conf", version_base="1.3"):
        yield compose
    GlobalHydra.instance().clear()


def run_command(main, argv: list[str], capsys) -> tuple[int, str, str]:
    """A command's ``main(argv)`` in this process: its exit code (0 when it returns), stdout and stderr.

    ``HYDRA_FULL_ERROR`` is unset so that errors print as a user sees them (one line)."""
    import os

    os.environ.pop("HYDRA_FULL_ERROR", None)
    try:
        main(argv)
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err
