"""Release check: build the sdist and the wheel, check them, install the wheel the way users do, and use it.

    python scripts/check_wheel.py                 # what `make check-wheel` and .ci/run do
    python scripts/check_wheel.py --keep DIR      # keep the venv and the outputs in DIR to look at them

Every test of the suite runs on the editable install of the checkout, which cannot see what the wheel leaves out
(it once left out ``landscape_gym.plotting``). This script, run by any Python that has ``build``, ``twine`` and
``check-wheel-contents`` (the ``dev`` extra):

1. builds the sdist and the wheel (``python -m build``: the wheel from the sdist, so the sdist is complete too)
   from a copy of the checkout's files (:func:`tracked_copy`: nothing is written into the checkout) and
   checks both with ``twine check`` and the wheel with ``check-wheel-contents``;
2. creates a fresh virtual environment in a temporary folder outside the checkout, installs ``torch==2.13.0``
   (the CPU build) and then the wheel with its dependencies;
3. from another temporary folder, with the checkout nowhere on ``sys.path``: imports every module of the installed
   package (walking it), runs the main job at a tiny budget end to end (``landscape-gym -m experiment=quickstart``:
   a CMA-ES and a PPO run with one slice each), then ``landscape-gym-slice``, ``landscape-gym-lines`` and
   ``landscape-gym-report`` on its output, ``examples/dqn.py`` (a plain loop with its ``LandscapeLogger``), and
   every Python snippet of the README.

It prints one line per step and exits non-zero at the first failure, with that step's output.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TORCH = "torch==2.13.0"  # the CPU build; installed before the package so pip never pulls a CUDA build
# The main job (conf/experiment/quickstart.yaml) at a budget that takes seconds: one slice per run, 3 x 3 grids.
TINY_QUICKSTART = ["-m", "experiment=quickstart", "horizon_s=1", "total_timesteps=400", "budgets.ppo=256",
                   "landscape.resolution=3", "landscape.slices=1", "landscape.final_resolution=3"]
# A README snippet is what a newcomer copies first: it must finish in about a minute on 2 cores.
SNIPPET_SECONDS = 300
# Every module of the installed package must import, with the checkout nowhere on sys.path.
WALK_IMPORTS = """
import importlib, pkgutil, sys
import landscape_gym
assert not any(p and __import__('pathlib').Path(p).resolve() == __import__('pathlib').Path(sys.argv[1]).resolve()
               for p in sys.path), 'the checkout is on sys.path'
names = [m.name for m in pkgutil.walk_packages(landscape_gym.__path__, 'landscape_gym.')]
for name in names:
    importlib.import_module(name)
print(len(names), 'modules imported from', landscape_gym.__file__, 'version', landscape_gym.__version__)
"""


class StepFailed(RuntimeError):
    pass


def run(step: str, cmd: list[str], *, cwd: Path, env: dict[str, str] | None = None, timeout: float = 900) -> str:
    """Run one step; print its name and seconds; raise with its output if it fails."""
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        raise StepFailed(f"{step}: exit {proc.returncode} after {seconds:.0f} s\n$ {' '.join(cmd)}\n"
                         f"--- stdout ---\n{proc.stdout[-6000:]}\n--- stderr ---\n{proc.stderr[-6000:]}")
    print(f"ok  {step} ({seconds:.0f} s)", flush=True)
    return proc.stdout


def readme_snippets(readme: Path) -> list[str]:
    """The README's ```python blocks, in order."""
    return re.findall(r"^```python\n(.*?)^```", readme.read_text(), flags=re.S | re.M)


def tracked_copy(dest: Path) -> Path:
    """The checkout's files that git does not ignore (``git ls-files -co --exclude-standard``: tracked, and new
    ones not yet added) copied into ``dest``: what a commit of the working tree would hold.

    Building from it keeps the build's by-products (``landscape_gym.egg-info``, ``build/``) out of the checkout,
    where a stale ``egg-info`` would give ``landscape_gym.__version__`` of an earlier version to anything run from
    the checkout's root, and keeps ignored files (outputs, caches) out of the sdist. Without git (an unpacked
    sdist) the files are the folder's own.
    """
    try:
        listed = subprocess.run(["git", "-C", str(REPO), "ls-files", "-co", "--exclude-standard", "-z"],
                                capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        shutil.copytree(REPO, dest, ignore=shutil.ignore_patterns("*.egg-info", "build", "dist", ".venv*"))
        return dest
    for name in filter(None, listed.decode().split("\0")):
        src = REPO / name
        if src.is_file():  # a tracked file deleted in the working tree is listed too
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def build(dist: Path) -> tuple[Path, Path]:
    source = tracked_copy(dist.parent / "source")
    run("build sdist and wheel", [sys.executable, "-m", "build", "--outdir", str(dist), str(source)], cwd=source)
    (wheel,) = dist.glob("landscape_gym-*.whl")
    (sdist,) = dist.glob("landscape_gym-*.tar.gz")
    run("twine check", [sys.executable, "-m", "twine", "check", "--strict", str(wheel), str(sdist)], cwd=dist)
    run("check-wheel-contents", [sys.executable, "-m", "check_wheel_contents", str(wheel)], cwd=dist)
    return wheel, sdist


def install(wheel: Path, venv: Path) -> Path:
    run("fresh venv", [sys.executable, "-m", "venv", str(venv)], cwd=venv.parent)
    python = venv / "bin" / "python"
    run(f"pip install {TORCH}", [str(python), "-m", "pip", "install", "-q", TORCH], cwd=venv.parent)
    run("pip install the wheel", [str(python), "-m", "pip", "install", "-q", str(wheel)], cwd=venv.parent)
    return venv / "bin"


def use(bin_dir: Path, work: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}", MPLBACKEND="Agg", HYDRA_FULL_ERROR="1",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    python = str(bin_dir / "python")
    print(run("import every module", [python, "-c", WALK_IMPORTS, str(REPO)], cwd=work, env=env).strip())

    out = work / "quickstart"
    run("landscape-gym (the main job, tiny)",
        [str(bin_dir / "landscape-gym"), *TINY_QUICKSTART, f"hydra.sweep.dir={out}"], cwd=work, env=env)
    ppo, cmaes = out / "ppo_halfcheetah_s0", out / "cmaes_halfcheetah_s0"  # the quickstart's subdir
    for folder, result in ((ppo, "model.zip"), (cmaes, "trajectory.npz")):
        for name in (result, "summary.json", "final_landscape.png", "tb"):
            if not (folder / name).exists():
                raise StepFailed(f"landscape-gym wrote no {folder / name}")
    slice_ = [str(bin_dir / "landscape-gym-slice"), "--resolution", "3", "--no-progress"]
    run("landscape-gym-slice of the PPO model", [*slice_, str(ppo / "model.zip"), "--out", str(work / "s_ppo")],
        cwd=work, env=env)
    run("landscape-gym-slice of the CMA-ES trajectory",
        [*slice_, str(cmaes / "trajectory.npz"), "--out", str(work / "s_cmaes")], cwd=work, env=env)
    (snapshot,) = sorted((ppo / "landscapes").glob("step-*/model.zip"))[:1]
    run("landscape-gym-lines interpolate",
        [str(bin_dir / "landscape-gym-lines"), "interpolate", str(snapshot), str(ppo / "model.zip"),
         "--n", "3", "--no-progress", "--out", str(work / "line")], cwd=work, env=env)
    run("landscape-gym-report", [str(bin_dir / "landscape-gym-report"), str(out)], cwd=work, env=env)

    # A single-file loop of examples/ (the DQN: the smallest) copied out and run against the installed wheel: the
    # framework-free LandscapeLogger as a user of another training loop gets it.
    example = work / "dqn.py"
    shutil.copyfile(REPO / "examples" / "dqn.py", example)
    run("examples/dqn.py with its LandscapeLogger",
        [python, example.name, "--total-timesteps", "600", "--learning-starts", "200", "--landscape-every", "300",
         "--landscape-resolution", "3", "--run-dir", "runs/dqn"], cwd=work, env=env, timeout=SNIPPET_SECONDS)
    if len(list((work / "runs" / "dqn" / "landscapes").glob("step-*"))) != 3:
        raise StepFailed("examples/dqn.py wrote no 3 landscape snapshots under runs/dqn/landscapes")

    for i, code in enumerate(readme_snippets(REPO / "README.md"), start=1):
        script = work / f"readme_{i}.py"
        script.write_text(code)
        run(f"README snippet {i}", [python, script.name], cwd=work, env=env, timeout=SNIPPET_SECONDS)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", type=Path, help="build, install and run in this folder and keep it "
                                                  "(default: a temporary folder, removed at the end)")
    args = parser.parse_args(argv)
    root = Path(tempfile.mkdtemp(prefix="landscape-gym-wheel-")) if args.keep is None else args.keep.resolve()
    if root.is_relative_to(REPO):
        parser.error(f"--keep {root} is inside the checkout {REPO}: the check must run outside it")
    root.mkdir(parents=True, exist_ok=True)
    try:
        wheel, _ = build(root / "dist")
        bin_dir = install(wheel, root / "venv")
        (root / "work").mkdir(exist_ok=True)
        use(bin_dir, root / "work")
    except (StepFailed, subprocess.TimeoutExpired) as err:
        print(f"FAILED {err}", file=sys.stderr)
        return 1
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    print(f"the wheel {wheel.name} works installed outside the checkout")
    return 0


if __name__ == "__main__":
    sys.exit(main())
