"""What a user sees, checked in a real browser: TensorBoard's first screen, the slices' colour bars, the offline report.

The other tests read event files and HTTP answers; these load the pages in headless Chromium (Debian's ``chromium``;
skipped without it) and look at the DOM it renders, at the pixels of its screenshots and at its network log:

1. **The slices are on TensorBoard's first screen.** A tiny run like one of the SB3 callback (two training slices
   and a final one on the default ``"running"`` colour scale, plus SB3-like ``charts/``, ``train/``, ``rollout/``
   and ``time/`` scalars in the same folder) is served by ``tensorboard --logdir``; the Time Series dashboard's DOM
   lists the ``Landscape`` card group first and its first card is ``Landscape/slice``, before any ``charts/`` or
   ``train/`` card, showing the latest slice (the page's ``/data/plugin/timeseries/imageData`` bytes are the images
   API's PNG of that step), and a 1400 x 1000 screenshot holds tens of thousands of viridis pixels (the slices' colour
   map), where the same page of a run without images holds none.
2. **Two successive slices have the same colour bar.** The two training slices, fetched through the server's image
   API, have pixel-identical colour bars with their tick labels (the band where the bar's vertical viridis gradient
   starts, to the image's right edge, below the title). With ``"running"`` limits this holds while a slice stays
   within the range seen so far, as here: the second slice's own range is narrower than the first's. The negative
   control, the same slices with ``color_limits=None`` (each slice its own range), gives different crops.
3. **The report makes no network request.** The report page, opened from a file, finishes drawing
   (``data-ready="yes"``) and Chromium's net log (``--log-net-log``) holds no request of the page. Chromium's own
   services ask Google hosts even with ``--disable-background-networking --disable-component-update --disable-sync``
   (the update client, the account list, network time); their requests have no document behind them (initiator
   ``"not an origin"``), while a page's request carries the page's origin (``"null"`` for a ``file:`` page). So the
   check is: no http(s)/ws(s) request with a document initiator, and no remote URL or host anywhere in the log but
   those of Chromium's own requests. A page with ``<img src="https://example.invalid/x.png">`` shows that the log
   catches a page's request (the network is closed here; a failed request is logged too).

Every server and browser is stopped by its process id (its process group) in a ``finally``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import numpy as np
import pytest
from matplotlib import colormaps

from landscape_gym.callbacks.tensorboard import LandscapeTensorBoardWriter
from landscape_gym.grid.landscape import Landscape, evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.plotting.color_scale import DEFAULT_COLOR_LIMITS, value_range
from landscape_gym.plotting.style import CMAP
from tests.tb_server import free_port, get, stop

pytest.importorskip("tensorboard")

RUN = "PPO_1"
STEPS = (10, 20)
EXTENTS = (2.0, 1.0)
"""The training slices' extents: the second slice lies inside the first, so its values lie within the first's range."""
FINAL_STEP = 30
SB3_TAGS = ("charts/episode_reward", "rollout/ep_rew_mean", "time/fps", "train/value_loss", "train/entropy_loss")
WINDOW = (1400, 1000)
VIRIDIS_TOLERANCE = 6
"""Largest channel difference (0-255) of a pixel that counts as a colour of the colour map."""
MIN_VIRIDIS_PIXELS = 20_000
"""Calibrated on TensorBoard 2.22 at 1400 x 1000: the two slice cards hold about 52,700 viridis pixels (26,000 a
card), the same page of a run without images none."""
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                  f"--window-size={WINDOW[0]},{WINDOW[1]}", "--virtual-time-budget=20000")
REMOTE_SCHEMES = ("http", "https", "ws", "wss")
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1", "[::1]")
NOT_AN_ORIGIN = "not an origin"
"""The net log's initiator of a request no document made (Chromium's own services)."""


# -- processes ---------------------------------------------------------------------------------------------------
def chromium() -> str:
    found = shutil.which("chromium")
    if found is None:
        pytest.skip("Chromium is not installed (Debian: apt-get install chromium)")
    return found


def browse(url: str, home: Path, *args: str, timeout: float = 120.0) -> str:
    """Headless Chromium on ``url`` with :data:`CHROMIUM_FLAGS` and ``args`` (a fresh profile under ``home``); its
    stdout (the DOM with ``--dump-dom``)."""
    profile = home / f"profile-{time.monotonic_ns()}"
    command = [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args, url]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "HOME": str(home)}, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        stop(proc)
    assert proc.returncode == 0, f"chromium exited with {proc.returncode}: {err[-2000:]}"
    return out


@pytest.fixture(scope="module")
def serve() -> Iterator[Any]:
    """``serve(logdir, scalars, images)``: a ``tensorboard --logdir`` on 127.0.0.1 on a free port, once it serves the
    ``scalars`` tags of :data:`RUN` and ``{image tag: number of steps}``; returns its base URL. Every server is
    stopped at the module's end."""
    started: list[subprocess.Popen] = []

    def ready(base: str, scalars: tuple[str, ...], images: dict[str, int]) -> bool:
        if not set(scalars) <= set(get(base, "/data/plugin/scalars/tags").get(RUN, {})):
            return False
        return all(len(get(base, "/data/plugin/images/images", run=RUN, tag=tag, sample=0)) == n
                   for tag, n in images.items())

    def start(logdir: Path, scalars: tuple[str, ...], images: dict[str, int] | None = None,
              timeout: float = 90.0) -> str:
        port = free_port()
        exe = Path(sys.executable).with_name("tensorboard")
        proc = subprocess.Popen([str(exe), "--logdir", str(logdir), "--host", "127.0.0.1", "--port", str(port)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        started.append(proc)
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert proc.poll() is None, "tensorboard exited early"
            try:
                if ready(base, scalars, images or {}):
                    return base
            except (urllib.error.URLError, ConnectionError, json.JSONDecodeError):
                pass  # not listening yet; an image tag not loaded yet answers 400
            time.sleep(0.25)
        raise AssertionError(f"tensorboard at {base} did not serve {scalars} and {images} of {RUN} in {timeout} s")

    try:
        yield start
    finally:
        for proc in started:
            stop(proc)


# -- runs --------------------------------------------------------------------------------------------------------
def training_slices() -> list[Landscape]:
    """Two slices around one center, the second (extent 1) inside the first (extent 2)."""
    f = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
    plane = random_plane(np.ones(4), seed=0, normalization="unit")
    return [evaluate(f, plane, extent=e, resolution=9) for e in EXTENTS]


def write_run(run_dir: Path, color_limits: Any = DEFAULT_COLOR_LIMITS, images: bool = True) -> list[Landscape]:
    """A run as the SB3 callback writes it: SB3's scalars, the training slices, the final slice (with images)."""
    from torch.utils.tensorboard import SummaryWriter

    sb3 = SummaryWriter(str(run_dir))  # SB3's logger writes into the same folder
    for step in (*STEPS, FINAL_STEP):
        for i, tag in enumerate(SB3_TAGS):
            sb3.add_scalar(tag, float(step + i), step)
    sb3.close()
    slices = training_slices()
    w = LandscapeTensorBoardWriter(run_dir, color_limits=color_limits, log_image=images)
    for step, ls in zip(STEPS, slices, strict=True):
        w.log(ls, step)
    if images:
        w.log_final(slices[1], FINAL_STEP, title="final slice")
    w.close()
    return slices


@pytest.fixture(scope="module")
def dashboard(tmp_path_factory, serve) -> tuple[str, list[Landscape]]:
    """The TensorBoard of a run on the default colour scale: its URL, and the training slices."""
    chromium()
    logdir = tmp_path_factory.mktemp("dashboard")
    slices = write_run(logdir / RUN)
    images = {"Landscape/slice": len(STEPS), "Landscape/slice_final": 1}
    return serve(logdir, ("landscape/center_value", *SB3_TAGS), images), slices


# -- pixels ------------------------------------------------------------------------------------------------------
_LUT = np.round(colormaps[CMAP](np.linspace(0.0, 1.0, 256))[:, :3] * 255).astype(int)
"""The colour map's 256 colours (0-255 RGB)."""


def colormap_index(image: np.ndarray, tolerance: int = VIRIDIS_TOLERANCE) -> np.ndarray:
    """Per pixel, the index (0-255) of the nearest colour of the colour map, or -1 when none is within
    ``tolerance``."""
    pixels = image[..., :3].reshape(-1, 3).astype(int)
    colours, inverse = np.unique(pixels, axis=0, return_inverse=True)
    distance = np.abs(colours[:, None, :] - _LUT[None]).max(axis=2)
    index = np.where(distance.min(axis=1) <= tolerance, distance.argmin(axis=1), -1)
    return index[inverse.ravel()].reshape(image.shape[:2])


def colour_bar(image: np.ndarray) -> tuple[int, int, int]:
    """``(left, top, bottom)`` of the colour bar: the rightmost band of columns that is mostly colour-map pixels,
    each row one colour across the band, the colours a vertical gradient over most of the map."""
    index = colormap_index(image)
    columns = np.flatnonzero((index >= 0).mean(axis=0) > 0.4)
    bands = np.split(columns, np.flatnonzero(np.diff(columns) > 1) + 1) if columns.size else []
    for band in reversed(bands):
        if band.size < 5:
            continue
        inner = index[:, band[1]:band[-1]]  # one column in from each edge
        middle = index[:, (band[0] + band[-1]) // 2]
        rows = np.flatnonzero(middle >= 0)
        gradient = middle[rows]
        one_colour_a_row = (inner[rows] == gradient[:, None]).mean() > 0.95
        steps = np.diff(gradient)
        monotonic = (steps >= 0).all() or (steps <= 0).all()
        if one_colour_a_row and monotonic and np.ptp(gradient) > 200:
            return int(band[0]), int(rows[0]), int(rows[-1])
    raise AssertionError(f"no colour bar found (bands of colour-map columns: {[(b[0], b[-1]) for b in bands]})")


def colour_bar_crop(image: np.ndarray) -> np.ndarray:
    """The colour bar with its frame, tick labels and label: from the bar's left edge (less its frame) to the image's
    right edge, from just above the bar (its top tick label; the title above differs by step) to the bottom."""
    left, top, _ = colour_bar(image)
    return image[max(top - 12, 0):, max(left - 3, 0):, :3]


def slice_images(base: str, run: str = RUN, tag: str = "Landscape/slice") -> dict[int, bytes]:
    """``{step: PNG bytes}`` of an image tag, through TensorBoard's images API."""
    entries = get(base, "/data/plugin/images/images", run=run, tag=tag, sample=0)
    return {int(e["step"]): get(base, "/data/plugin/images/individualImage?" + e["query"]) for e in entries}


# -- the TensorBoard page ----------------------------------------------------------------------------------------
def card_groups(dom: str) -> str:
    """The part of the Time Series DOM after the pinned cards: the card groups."""
    start = dom.find("<metrics-card-groups")
    assert start >= 0, "no <metrics-card-groups> in the DOM: not TensorBoard's Time Series dashboard?"
    return dom[start:]


def group_titles(groups: str) -> list[str]:
    """The headings of the card groups, in page order (``<span class="group-title" title="...">``)."""
    return re.findall(r'class="card-group".*?class="group-title"[^>]*>\s*([^<]*?)\s*<', groups, flags=re.DOTALL)


def card_titles(groups: str) -> list[str]:
    """The titles of the rendered cards, in page order (``<tb-truncated-path title="tag">``; a card far below the
    first screen is not rendered)."""
    return re.findall(r'<tb-truncated-path\b[^>]*\btitle="([^"]*)"', groups)


@pytest.mark.slow
def test_the_slices_are_on_the_first_screen_of_tensorboard(dashboard, serve, tmp_path):
    base, _ = dashboard
    groups = card_groups(browse(f"{base}/#timeseries", tmp_path, "--dump-dom"))
    headings = group_titles(groups)
    assert headings and headings[0] == "Landscape", headings
    assert {"charts", "train"} <= set(headings), headings  # SB3's groups are there, after the slices
    titles = card_titles(groups)
    assert titles and titles[0] == "Landscape/slice", titles
    sb3 = [i for i, t in enumerate(titles) if t.startswith(("charts/", "train/"))]
    assert sb3, f"no charts/ or train/ card rendered on the first screen: {titles}"  # else the order is not tested
    assert titles.index("Landscape/slice") < min(sb3), titles
    # The first card shows the latest training slice: the image the images API gives for step 20.
    img = re.search(r"<img\b[^>]*>", groups)
    assert img is not None, "no image in the card groups"
    alt, src = (re.search(rf'\b{name}="([^"]*)"', img.group(0)) for name in ("alt", "src"))
    assert alt is not None and src is not None, img.group(0)
    assert alt.group(1) == f"Image at step {STEPS[-1]}", img.group(0)
    shown = get(base, "/" + src.group(1).replace("&amp;", "&").lstrip("/"))
    assert shown == slice_images(base)[STEPS[-1]]

    # The pixels: the first screen holds the slices' colours; the same page of a run without images holds none.
    def viridis_pixels(url: str, name: str) -> int:
        shot = tmp_path / name
        browse(url, tmp_path, f"--screenshot={shot}")
        image = iio.imread(shot)
        assert image.shape[:2] == (WINDOW[1], WINDOW[0])
        return int(np.count_nonzero(colormap_index(image) >= 0))

    with_slices = viridis_pixels(f"{base}/#timeseries", "first_screen.png")
    control_dir = tmp_path / "no_images"
    write_run(control_dir / RUN, images=False)
    control = serve(control_dir, ("landscape/center_value", *SB3_TAGS))
    without = viridis_pixels(f"{control}/#timeseries", "no_images.png")
    assert with_slices >= MIN_VIRIDIS_PIXELS, (with_slices, without)
    assert without < MIN_VIRIDIS_PIXELS // 20, (with_slices, without)


@pytest.mark.slow
def test_two_successive_slices_have_the_same_colour_bar(dashboard, serve, tmp_path):
    base, slices = dashboard
    first, second = (value_range(ls) for ls in slices)
    assert first[0] <= second[0] < second[1] < first[1]  # the second's own range is narrower: not trivially equal
    pngs = slice_images(base)
    assert sorted(pngs) == list(STEPS)
    images = [iio.imread(pngs[s]) for s in STEPS]
    assert not np.array_equal(images[0], images[1])  # titles, axes and contours differ
    crops = [colour_bar_crop(im) for im in images]
    assert crops[0].shape == crops[1].shape and crops[0].shape[1] >= 30, [c.shape for c in crops]
    assert np.array_equal(crops[0], crops[1]), "the colour bars of two successive slices differ"

    # Negative control: each slice on its own range gives two different colour bars.
    own = tmp_path / "own_range"
    write_run(own / RUN, color_limits=None)
    other = serve(own, ("landscape/center_value",), {"Landscape/slice": len(STEPS)})
    own_crops = [colour_bar_crop(iio.imread(png)) for _, png in sorted(slice_images(other).items())]
    assert np.array_equal(own_crops[0], crops[0])  # the first slice: its own range is the running one
    assert not np.array_equal(own_crops[0], own_crops[1]), "the check cannot tell two colour scales apart"
    width = min(c.shape[1] for c in own_crops)  # the bar moves when its tick labels change width: same size too
    assert not np.array_equal(own_crops[0][:, :width], own_crops[1][:, :width])


# -- the report --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Seen:
    """A URL or host in a net log event's params."""

    value: str
    source: int
    event: str


def read_netlog(path: Path) -> tuple[dict, list[dict]]:
    """``(constants, events)`` of a Chromium net log; a log cut short (Chromium killed before it closed the file)
    gives its events up to the last complete one."""
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        log = json.loads(text)
        return log["constants"], log["events"]
    except json.JSONDecodeError:
        pass
    decoder = json.JSONDecoder()
    constants, _ = decoder.raw_decode(text, text.index("{", text.index('"constants"')))
    at = text.index("[", text.index('"events"')) + 1
    events = []
    while True:
        while at < len(text) and text[at] in " \t\r\n,":
            at += 1
        if at >= len(text) or text[at] == "]":
            break
        try:
            event, at = decoder.raw_decode(text, at)
        except json.JSONDecodeError:
            break
        events.append(event)
    return constants, events


def _strings(params: Any, key: str = "") -> Iterator[tuple[str, str]]:
    """Every ``(key, string)`` in nested params."""
    if isinstance(params, dict):
        for k, v in params.items():
            yield from _strings(v, k)
    elif isinstance(params, list):
        for v in params:
            yield from _strings(v, key)
    elif isinstance(params, str):
        yield key, params


def host_of(value: str) -> str:
    """The host of a URL (``scheme://host[:port]/...``) or of a bare ``host[:port]``."""
    return (urllib.parse.urlsplit(value).hostname if "://" in value else value.rsplit(":", 1)[0]) or ""


def is_remote(key: str, value: str) -> bool:
    """A URL of :data:`REMOTE_SCHEMES`, or a bare host that is not this machine."""
    scheme = value.split(":", 1)[0].lower() if "://" in value else ""
    if scheme:
        return scheme in REMOTE_SCHEMES and host_of(value) not in LOCAL_HOSTS
    return key == "host" and bool(value) and value not in LOCAL_HOSTS and host_of(value) not in LOCAL_HOSTS


@dataclass
class NetLog:
    """What a net log says went, or would have gone, to the network."""

    remote: list[Seen]
    """Every remote URL or host in any event's params (keys ``url``, ``original_url``, ``new_url``, ``host``...)."""
    initiators: dict[int, str]
    """The initiator of every URL request (by its source id), from its ``URL_REQUEST_START_JOB``."""

    @classmethod
    def read(cls, path: Path) -> NetLog:
        constants, events = read_netlog(path)
        names = {number: name for name, number in constants["logEventTypes"].items()}
        remote, initiators = [], {}
        for e in events:
            params, source, name = e.get("params") or {}, int(e["source"]["id"]), names.get(e["type"], "")
            if name == "URL_REQUEST_START_JOB" and "url" in params:
                initiators[source] = str(params.get("initiator", ""))
            for key, value in _strings(params):
                if (key.endswith("url") or key == "host") and is_remote(key, value):
                    remote.append(Seen(value, source, name))
        return cls(remote, initiators)

    def page_requests(self) -> list[str]:
        """Remote URLs of requests a document made (an initiator that is an origin)."""
        return sorted({s.value for s in self.remote if s.source in self.initiators and "://" in s.value
                       and self.initiators[s.source] != NOT_AN_ORIGIN})

    def own_hosts(self) -> set[str]:
        """Hosts that Chromium's own services asked for (requests with no document behind them)."""
        return {host_of(s.value) for s in self.remote if self.initiators.get(s.source) == NOT_AN_ORIGIN}

    def unexplained(self) -> list[str]:
        """Remote URLs and hosts anywhere in the log (DNS look-ups, sockets...) that no request of Chromium's own
        services explains."""
        own = self.own_hosts()
        return sorted({s.value for s in self.remote if host_of(s.value) not in own})


def load_with_netlog(page: Path, home: Path) -> tuple[str, NetLog]:
    """The DOM of ``page`` (a file) in headless Chromium, and the net log of that visit."""
    log = home / f"netlog-{time.monotonic_ns()}.json"
    dom = browse(page.resolve().as_uri(), home, f"--log-net-log={log}", "--net-log-capture-mode=Default",
                 "--dump-dom")
    assert log.exists(), "chromium wrote no net log"
    return dom, NetLog.read(log)


def write_report_run(run_dir: Path) -> Path:
    """A small CMA-ES-like run (saved slices, TensorBoard scalars, a final slice, a config) and its report."""
    from landscape_gym.runs.report import write_report

    f = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
    plane = random_plane(np.zeros(4), seed=0, normalization="unit")
    w = LandscapeTensorBoardWriter(run_dir / "tb" / "cmaes_1", log_image=False)
    for g in (1, 2):
        ls = evaluate(f, plane.at(np.full(4, 0.5 * g)), extent=1.0, resolution=5, metadata={"generation": g})
        ls.save(run_dir / "landscapes" / f"generation-{g:06d}")
        w.log(ls, 100 * g)
    w.close()
    evaluate(f, plane.at(np.full(4, 0.5)), extent=1.5, resolution=7).save(run_dir / "final_landscape")
    (run_dir / ".hydra").mkdir()
    (run_dir / ".hydra" / "config.yaml").write_text("algo:\n  name: cmaes\n  sigma0: 0.5\n")
    return write_report(run_dir)


@pytest.mark.slow
def test_the_report_makes_no_network_request(tmp_path):
    chromium()
    page = write_report_run(tmp_path / "run")
    dom, log = load_with_netlog(page, tmp_path)
    assert 'data-ready="yes"' in dom, dom[-2000:]  # the page's script ran to its end
    assert log.page_requests() == [], log.page_requests()
    assert log.unexplained() == [], (log.unexplained(), sorted(log.own_hosts()))


@pytest.mark.slow
def test_the_net_log_catches_a_page_request(tmp_path):
    """The negative control of the report's check: an image from elsewhere is in the log as the page's request."""
    chromium()
    page = tmp_path / "remote_image.html"
    page.write_text('<!doctype html><html><body><img src="https://example.invalid/x.png"><p>hi</p></body></html>',
                    encoding="utf-8")
    dom, log = load_with_netlog(page, tmp_path)
    assert "<p>hi</p>" in dom
    assert "https://example.invalid/x.png" in log.page_requests(), log.page_requests()
    assert any(host_of(u) == "example.invalid" for u in log.unexplained()), log.unexplained()
    # A log cut short still reads, up to its last complete event.
    (full,) = tmp_path.glob("netlog-*.json")
    text = full.read_text(encoding="utf-8")
    cut = tmp_path / "cut.json"
    cut.write_text(text[: text.index('"events"') + (len(text) - text.index('"events"')) // 2], encoding="utf-8")
    constants, events = read_netlog(cut)
    assert constants["logEventTypes"] and 0 < len(events) < len(read_netlog(full)[1])
