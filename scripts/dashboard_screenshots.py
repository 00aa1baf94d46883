"""Screenshots of the real dashboard for docs/dashboard.md: a tiny run, a TensorBoard server, headless Chromium.

Reads top to bottom:

1. ``tiny_run``: PPO on Pendulum-v1 (``net_arch=[8]``) with the drop-in ``LandscapeCallback`` (a slice every 1,024
   steps around the current policy, on the run's running colour scale, with both health probes and the optimizer's
   path, a snapshot every 512 steps, sliced at the end), a finer final slice around the trained
   policy (``log_final``, and ``final_landscape.png`` at 200 dpi), the run's animation (``animate_run``) and its
   report (``landscape-gym-report``).
2. ``serve``: ``tensorboard --logdir`` on 127.0.0.1 on a free port, until it serves the run's landscape tags.
3. ``screenshot``: ``chromium --headless --screenshot`` of what TensorBoard shows first (``#timeseries``: the
   slices), of the Scalars (the landscape values; the health numbers), Images (all; the path's), Text (the final
   slice's table), HParams and Custom Scalars dashboards (TensorBoard's URL fragments ``#scalars`` with a
   ``tagFilter``, ``#images``, ``#text``, ``#hparams``, ``#custom_scalars``) and of the report page, each given
   ``--virtual-time-budget`` to load and render; every PNG is then downscaled to a palette image (Pillow) so that
   the set stays small.
4. The server is stopped by its pid, whatever happens.

Usage: ``python scripts/dashboard_screenshots.py [--out docs/img] [--keep DIR] [--max-width 1000]`` (Debian's
``chromium`` package).
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

import torch

CHROMIUM = "/usr/bin/chromium"
PAGES = {  # file name: (URL fragment or "report", window size)
    "dashboard_first_screen.png": ("#timeseries", (1400, 1000)),
    "dashboard_scalars.png": ("#scalars&tagFilter=landscape%2F(center|best)_value%7Ckappa", (1400, 1000)),
    "dashboard_images.png": ("#images", (1400, 900)),
    "dashboard_summary.png": ("#text", (1400, 1000)),
    "dashboard_hparams.png": ("#hparams", (1400, 700)),
    "dashboard_custom_scalars.png": ("#custom_scalars", (1400, 1150)),
    "dashboard_health.png": ("#scalars&tagFilter=landscape%2F(roughness|local_optima_blurred|gradient_cliffs|"
                             "top_curvature|mean_terminated)$", (1400, 1000)),
    "dashboard_path.png": ("#images&tagFilter=Landscape%2Fslice_path", (1400, 900)),
    "report.png": ("report", (1400, 2300)),
}


def tiny_run(root: Path) -> Path:
    """A PPO run with the callback; returns its TensorBoard run folder (with ``landscapes/`` and the report)."""
    from stable_baselines3 import PPO

    from landscape_gym.analysis.plane_kinds import make_plane
    from landscape_gym.callbacks import LandscapeCallback, LandscapeTensorBoardWriter
    from landscape_gym.cli.train_common import policy_objective, save_landscape
    from landscape_gym.grid.slicing import take_slice
    from landscape_gym.runs.animation import animate_run
    from landscape_gym.runs.report import write_report

    torch.set_num_threads(1)
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=512, batch_size=128, n_epochs=4, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]}, tensorboard_log=str(root / "tb"))
    callback = LandscapeCallback("Pendulum-v1", every_timesteps=1024, resolution=9, max_steps=100, mode="sync",
                                 color_limits="running", at_start=True, health=("gradient_line", "curvature"),
                                 path=True, path_every=512)
    model.learn(6144, callback=callback, tb_log_name="PPO_Pendulum")
    (tb_run,) = (root / "tb").iterdir()
    f = policy_objective(model, "Pendulum-v1", n_episodes=1, max_steps=100, deterministic=True, seed=0)
    try:
        plane = make_plane("random", f.center, objective=f, seed=0, normalization="filter")
        final = take_slice(f, plane, extent=1.0, resolution=15, batch_size=15, center_name="trained policy",
                           metadata={"kind": "policy", "algorithm": type(model).__name__}).landscape
    finally:
        f.close()
    writer = LandscapeTensorBoardWriter(tb_run, layout=False, color_limits=callback.color_scale)
    title = "PPO Pendulum-v1, final slice"
    writer.log_final(final, int(model.num_timesteps), title=title)
    writer.close()
    save_landscape(final, tb_run / "final_landscape", None, title)
    animate_run(tb_run)
    write_report(tb_run)
    return tb_run


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serve(logdir: Path) -> tuple[subprocess.Popen, str]:
    """Start TensorBoard and wait until it serves the landscape scalars; returns the process and its URL."""
    port = _free_port()
    exe = Path(sys.executable).with_name("tensorboard")
    proc = subprocess.Popen([str(exe), "--logdir", str(logdir), "--host", "127.0.0.1", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError("tensorboard exited early")
        try:
            with urllib.request.urlopen(base + "/data/plugin/scalars/tags", timeout=5) as r:
                tags = json.loads(r.read())
            if any("result/final_center_value" in t for t in tags.values()):
                return proc, base
        except (urllib.error.URLError, ConnectionError, json.JSONDecodeError):
            pass
        time.sleep(0.5)
    proc.terminate()
    raise RuntimeError(f"tensorboard at {base} did not serve the run in time")


def screenshot(url: str, out: Path, size: tuple[int, int], budget_ms: int = 20000, max_width: int = 1000) -> None:
    """One headless Chromium screenshot of ``url``, downscaled to at most ``max_width`` px wide (0: as taken), 256
    colours."""
    from PIL import Image

    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--hide-scrollbars", f"--user-data-dir={profile}",
                        f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={budget_ms}",
                        f"--screenshot={out}", url], check=True, capture_output=True, timeout=180)
    with Image.open(out) as img:
        img = img.convert("RGB")
        if max_width and img.width > max_width:
            img = img.resize((max_width, round(img.height * max_width / img.width)), Image.LANCZOS)
        img.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(out, optimize=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "img")
    parser.add_argument("--keep", type=Path, default=None, help="keep the run in this folder (default: a temp one)")
    parser.add_argument("--max-width", type=int, default=1000,
                        help="downscale the screenshots to this width in px (0: the browser's pixels, to judge "
                        "legibility at TensorBoard's own size)")
    args = parser.parse_args()
    root = args.keep or Path(tempfile.mkdtemp(prefix="landscape-dashboard-"))
    args.out.mkdir(parents=True, exist_ok=True)
    tb_run = tiny_run(root)
    proc, base = serve(root / "tb")
    try:
        for name, (where, size) in PAGES.items():
            url = (tb_run / "report.html").as_uri() if where == "report" else f"{base}/{where}"
            screenshot(url, args.out / name, size, max_width=args.max_width)
            print(f"{args.out / name}: {(args.out / name).stat().st_size / 1024:.0f} KiB ({url})")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
    if args.keep is None:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
