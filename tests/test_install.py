"""What ``pip install`` gives: the wheel holds every module of the source tree, and one version everywhere.

The whole suite runs on the editable install of the checkout, which cannot see a module the wheel leaves out (a
hand-written package list once left out ``landscape_gym.plotting``). These tests build the wheel and compare it with
the source tree file by file; ``scripts/check_wheel.py`` (``make check-wheel``, run by ``.ci/run``) installs it into a
fresh virtual environment and runs the commands from outside the checkout.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import tomllib

REPO = Path(__file__).resolve().parents[1]
PROBE = "import landscape_gym, landscape_gym.callbacks as c; print(landscape_gym.__file__); print(c.__file__)"
# source folder -> where its files go in the wheel (the package-dir mapping of setup.py)
INSTALLED_AS = {"landscape_gym": "landscape_gym", "callbacks": "landscape_gym/callbacks", "conf": "landscape_gym/conf"}
SHIPPED = ("*.py", "*.yaml", "py.typed")


def source_files() -> set[str]:
    """Every file of the source tree that the wheel must hold, under its installed path."""
    tracked = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", *INSTALLED_AS], cwd=REPO,
                             capture_output=True, text=True, check=True).stdout.split()
    found = set()
    for name in tracked:
        path = Path(name)
        if not any(path.match(pattern) for pattern in SHIPPED) or not (REPO / path).exists():
            continue
        top, *rest = path.parts
        found.add("/".join([INSTALLED_AS[top], *rest]))
    return found


def pyproject_version() -> str:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]


def test_editable_or_source_install_imports_callbacks():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, cwd="/")
    pkg, cb = out.stdout.split()
    assert Path(cb).name == "__init__.py"
    assert Path(cb).parent.name == "callbacks"  # the top-level folder, mapped by package-dir


def test_one_version_source():
    import landscape_gym

    version = pyproject_version()
    assert landscape_gym.__version__ == version  # read from the installed metadata, never written twice in code
    cff = re.search(r"^version:\s*(\S+)", (REPO / "CITATION.cff").read_text(), flags=re.M)
    assert cff and cff.group(1) == version, "CITATION.cff's version differs from pyproject.toml's"
    # A development version (0.3.0.dev0) is what [Unreleased] describes; a release has a section of its own.
    section = "Unreleased" if ".dev" in version else re.escape(version)
    assert re.search(rf"^## \[{section}\]", (REPO / "CHANGELOG.md").read_text(), flags=re.M), (
        f"CHANGELOG.md has no section for {version}")
    if ".dev" in version:
        assert f"The version is {version}." in (REPO / "CHANGELOG.md").read_text()


@pytest.mark.slow
def test_wheel_holds_every_module_of_the_source_tree(wheel_file):
    with zipfile.ZipFile(wheel_file) as whl:
        names = set(whl.namelist())
    expected = source_files()
    assert {"landscape_gym/__init__.py", "landscape_gym/plotting/__init__.py", "landscape_gym/callbacks/sb3.py",
            "landscape_gym/conf/config.yaml", "landscape_gym/py.typed"} <= expected  # the walk itself works
    missing = sorted(expected - names)
    assert not missing, f"the wheel leaves out {len(missing)} file(s) of the source tree: {missing}"
    stray = sorted(n for n in names if "__pycache__" in n or n.endswith(".pyc"))
    assert not stray, stray
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    with zipfile.ZipFile(wheel_file) as whl:
        metadata = whl.read(meta).decode()
    assert f"Version: {pyproject_version()}" in metadata and "License-Expression: MIT" in metadata


@pytest.mark.slow
def test_wheel_install_imports_callbacks(tmp_path, wheel_site):
    site = wheel_site
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, cwd=tmp_path,
                         env=env)
    pkg, cb = out.stdout.split()
    assert Path(pkg).is_relative_to(site), pkg
    assert Path(cb) == site / "landscape_gym" / "callbacks" / "__init__.py"


def test_the_docs_install_the_extras_the_makefile_installs():
    """docs/install.md and docs/commands.md show the set-up by hand: the same extras as `make`."""
    import re

    repo = Path(__file__).resolve().parents[1]
    extras = re.search(r"^EXTRAS := (\S+)$", (repo / "Makefile").read_text(), re.MULTILINE)
    assert extras is not None
    for page in ("install.md", "commands.md"):
        assert f'pip install -e ".[{extras[1]}]"' in (repo / "docs" / page).read_text(), page
