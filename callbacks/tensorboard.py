"""One landscape into TensorBoard: an image, a 3D mesh and scalars under a fixed tag layout, each with its description.

Holds:

- :class:`LandscapeTensorBoardWriter`: :meth:`~LandscapeTensorBoardWriter.log` writes one
  :class:`~landscape_gym.grid.landscape.Landscape` at a step (the image ``Landscape/slice``, 840 px wide, titled with
  the run, the step, the plane and the extent in words, on the run's colour scale; the mesh on the run's height
  scale; the scalars under ``landscape/``); :meth:`~LandscapeTensorBoardWriter.log_final` the final slice (image,
  mesh, its numbers as one table in the Text tab, and the HParams tab's metrics);
  :meth:`~LandscapeTensorBoardWriter.log_results` other final results (the best return);
  :meth:`~LandscapeTensorBoardWriter.log_path` an optimizer's path on its slice and
  :meth:`~LandscapeTensorBoardWriter.log_line` a 1D line; :meth:`~LandscapeTensorBoardWriter.scalar` and
  :meth:`~LandscapeTensorBoardWriter.text` any other item (``skipped``, ``errors``, ...);
  :meth:`~LandscapeTensorBoardWriter.log_hparams` the HParams tab; :meth:`~LandscapeTensorBoardWriter.close`
  writes the Custom Scalars layout of the charts the run has data for
  (:func:`~landscape_gym.callbacks.tensorboard_tags.custom_scalars_layout`). The SB3 callback and the CMA-ES
  hook both use it: their runs look alike.
- Re-exported from :mod:`landscape_gym.callbacks.tensorboard_tags` (the tag layout): :data:`TAGS`,
  :data:`SCALAR_TAGS`, :data:`PATH_TAGS`, :data:`TAG_DESCRIPTIONS`, :func:`describe`, :func:`landscape_scalars`,
  :func:`custom_scalars_layout`, :func:`image_tag`, :data:`FINAL_SLICE_TAG`, :data:`FINAL_SCALAR_PREFIX`,
  :data:`RESULT_TAGS`.

Why the HParams entry is a run of its own (``<log_dir>/hparams``): TensorBoard's HParams tab builds its columns
from every run's ``session_start_info`` (the union over the runs shown, with ``differs`` computed over them) only
when no run holds an ``experiment`` summary (else it takes the first one it finds, with that run's columns only),
and its metrics from every scalar of a session's run and its sub-runs
(``tensorboard/plugins/hparams/backend_context.py``). So the writer writes the session start alone, and the final
results (:data:`RESULT_TAGS`) beside it, in a folder that holds nothing else.

Why the summaries are built here: ``SummaryWriter.add_scalar``/``add_image``/``add_mesh`` take no description, and
TensorBoard shows ``SummaryMetadata.summary_description`` of a tag's first summary. So the writer builds them with
``torch.utils.tensorboard.summary``, sets the description on a tag's first write and hands them to the writer's
``file_writer``; scalars stay ``simple_value`` summaries (``EventAccumulator.Scalars`` reads them as SB3's).
torch (for ``torch.utils.tensorboard``) and matplotlib are imported when a writer is made.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_choice, check_int
from landscape_gym.grid.landscape import Landscape
from landscape_gym.plotting.color_scale import RunColorLimits

from .tensorboard_tags import (
    FINAL_SCALAR_PREFIX,
    FINAL_SLICE_TAG,
    HPARAMS_RUN,
    PATH_TAGS,
    RESULT_TAGS,
    SCALAR_TAGS,
    SUMMARY_TAG,
    TAG_DESCRIPTIONS,
    TAGS,
    custom_scalars_layout,
    describe,
    image_tag,
    landscape_scalars,
    summary_markdown,
)

__all__ = [
    "FINAL_SCALAR_PREFIX",
    "FINAL_SLICE_TAG",
    "PATH_TAGS",
    "RESULT_TAGS",
    "SCALAR_TAGS",
    "TAGS",
    "TAG_DESCRIPTIONS",
    "LandscapeTensorBoardWriter",
    "custom_scalars_layout",
    "describe",
    "image_tag",
    "landscape_scalars",
]

_PLANE_WORDS = {"random": "random plane", "eigenvector": "Hessian plane (extreme eigenvectors)",
                "pca": "PCA plane of the path", "custom": "given plane", "covariance": "CMA-ES covariance plane",
                "hessian": "Hessian plane (extreme eigenvectors)"}
_NORMALIZATION_WORDS = {
    "filter": "filter-normalized directions: each filter of a direction as long as that filter of the center",
    "layer": "layer-normalized directions: each tensor of a direction as long as that tensor of the center",
    "unit": "unit-length directions: 1 is a distance of 1 in parameter space",
    "mean_length": "directions of the mean length of uniform [-1, 1] vectors",
    "none": "raw Gaussian directions",
    "custom": "the given directions",
}
_TB_FIGURE_SIZE = (8.4, 6.4)
"""Inches of a TensorBoard slice image at 100 dpi: 840 x 640 px."""


def plane_words(landscape: Landscape) -> str:
    """The plane and its extent in words, for titles: what ``±1`` means on this slice.

    Example:
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> from landscape_gym.grid.planes import random_plane
        >>> from landscape_gym.grid.landscape import evaluate
        >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
        >>> plane_words(evaluate(f, random_plane(f.center, seed=0), resolution=3))
        'random plane; α, β from −1 to 1 times the directions (unit-length directions: 1 is a distance of 1 in \
parameter space)'
    """
    plane = landscape.plane
    kind = str(landscape.metadata.get("plane_kind") or plane.kind)
    a0, a1, b0, b1 = (float(landscape.alpha[0]), float(landscape.alpha[-1]), float(landscape.beta[0]),
                      float(landscape.beta[-1]))
    if np.isclose(a0, -a1) and np.isclose(b0, -b1) and np.isclose(a1, b1):
        extent = f"α, β from −{a1:.3g} to {a1:.3g} times the directions"
    else:
        extent = f"α from {a0:.3g} to {a1:.3g}, β from {b0:.3g} to {b1:.3g} times the directions"
    norm = _NORMALIZATION_WORDS.get(str(plane.normalization), str(plane.normalization))
    return f"{_PLANE_WORDS.get(kind, kind + ' plane')}; {extent} ({norm})"


def _run_name(log_dir: str) -> str:
    """A run's short name from its folder: a CLI run's ``<run>/tb/ppo_1`` (``<run>`` holds ``.hydra/``) is
    ``<run>``, any other folder its own name (``runs/PPO_1``: ``PPO_1``)."""
    path = os.path.normpath(os.path.abspath(log_dir))
    parent, name = os.path.split(path)
    run = os.path.dirname(parent)
    cli = os.path.basename(parent) == "tb" and os.path.isdir(os.path.join(run, ".hydra"))
    return os.path.basename(run) if cli else name

def center_label_of(landscape: Landscape) -> str:
    from landscape_gym.plotting.style import center_label

    return center_label(landscape)


def _hparam_value(value: Any) -> Any:
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int | float | np.integer | np.floating):
        return float(value) if isinstance(value, float | np.floating) else int(value)
    return str(value)


def _mesh_view(vertices: np.ndarray) -> dict[str, Any]:
    """The mesh viewer's camera: above one corner of the surface, looking at its center (the viewer centers it).

    Its default camera looks straight down the z axis from close by (a slice seen as a flat patch); the viewer reads
    ``camera.position``/``camera.lookAt`` from the summary's JSON config, the rest from its defaults (fov 75)."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    w = float(max(np.ptp(v[:, 0]), np.ptp(v[:, 2]), 1e-9))
    return {"camera": {"position": [0.6 * w, 0.55 * w, 0.8 * w], "lookAt": [0.0, 0.0, 0.0]}}


class LandscapeTensorBoardWriter:
    """Write landscapes to TensorBoard with the tag layout of :data:`TAGS`, each tag with its description.

    Args:
        log_dir: folder of the event files (ignored when ``writer`` is given).
        writer: an existing ``torch.utils.tensorboard.SummaryWriter`` to share (for example the one of SB3's
            TensorBoard logger); it is flushed but never closed here.
        prefix: tag namespace.
        surface: draw the 3D surface beside the contours in the images (the mesh tab has it too, to turn); off,
            an image is the contours alone.
        figure_size: (width, height) of the images in inches (default 8.4 x 6.4: 840 x 640 px at 100 dpi, the
            title of run, step, plane and extent on three lines; 12 x 5.4 with ``surface``), at ``dpi``.
        scale: of the images: ``"linear"``, ``"log"`` (the gap to the best value), ``"symlog"`` or ``"auto"``
            (log where the gaps span over two decades; decided on the first slice and kept for the run).
        log_image: turn the images off.
        log_mesh: write the 3D mesh too (off by default): TensorBoard's mesh viewer shows neither the run, the
            tag, axes nor a colour bar, and lists every mesh twice (under "all tags" and under its group), so a
            mesh cannot be read there; the images and the report's 3D surface (axes, colour bar, the value under
            the mouse) show the same surface. On, each slice and the final one have a mesh, all on one colour and
            one height scale over the run.
        color_limits: the colour limits of the images and meshes over the run: ``None`` (each slice its own
            range), ``"first"`` (the first slice's range for every later one), ``"running"`` (the union of the
            ranges so far), a fixed ``(lo, hi)``, or a :class:`~landscape_gym.plotting.color_scale.RunColorLimits`
            to share (for example across writers of one run). A value outside the limits takes the nearest limit's
            colour. On a log scale the limits are gaps to the best value, from the slices' floor (the smallest so
            far with ``"running"``, else the first's) to the width of the run's range: a colour is one gap at every
            step.
        layout: write the Custom Scalars layout (:func:`custom_scalars_layout`, the charts this run has data for)
            when the writer is closed, unless the run's folder has one.
        run_name: the run's name in the image titles (default: the run folder's name, ``<run>`` of
            ``<run>/tb/ppo_1``).

    Example:
        >>> import tempfile
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> from landscape_gym.grid.planes import random_plane
        >>> from landscape_gym.grid.landscape import evaluate
        >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
        >>> ls = evaluate(f, random_plane(f.center, seed=0), resolution=5)
        >>> with tempfile.TemporaryDirectory() as d:
        ...     w = LandscapeTensorBoardWriter(d, color_limits="first")
        ...     scalars = w.log(ls, step=0)
        ...     w.close()
        >>> scalars["best_value"], w.color_scale.limits[0], image_tag("slice")
        (0.0, 0.0, 'Landscape/slice')
    """

    def __init__(
        self,
        log_dir: str | os.PathLike | None = None,
        *,
        writer: Any = None,
        prefix: str = "landscape",
        surface: bool = False,
        figure_size: tuple[float, float] | None = None,
        dpi: int = 100,
        scale: str = "linear",
        log_image: bool = True,
        log_mesh: bool = False,
        color_limits: str | tuple[float, float] | RunColorLimits | None = None,
        layout: bool = True,
        run_name: str | None = None,
    ) -> None:
        if writer is None and log_dir is None:
            raise ValueError("give `log_dir` (a folder for the event files) or `writer` (a SummaryWriter)")
        if not isinstance(prefix, str) or not prefix or prefix.endswith("/"):
            raise ValueError(f"`prefix` should be a non-empty tag namespace, no trailing '/'. Received {prefix!r}")
        from landscape_gym.plotting import SCALES

        self.dpi, scale = check_int(dpi, "dpi", low=10), check_choice(scale, "scale", SCALES)
        self.color_scale = (color_limits if isinstance(color_limits, RunColorLimits)
                            else RunColorLimits(color_limits))
        """The run's colour limits (a :class:`~landscape_gym.plotting.color_scale.RunColorLimits`; its ``limits``
        are those of the last image)."""
        if writer is None:
            from torch.utils.tensorboard import SummaryWriter

            writer = SummaryWriter(log_dir=str(log_dir))
            self._owned = True
        else:
            self._owned = False
        self.writer = writer
        self.prefix = prefix
        self.surface = bool(surface)
        self.figure_size = None if figure_size is None else (float(figure_size[0]), float(figure_size[1]))
        self.image_scale: str | None = None if scale == "auto" else scale
        """The images' colour scale (None until ``scale="auto"`` saw a slice with finite values)."""
        self._gap_floor: float | None = None  # the log scale's floor over the run (gap units)
        self.log_image = bool(log_image)
        self.log_mesh = bool(log_mesh)
        self._layout_pending = bool(layout)
        self._mesh_frame: tuple[tuple[float, float], float] | None = None  # the run's height scale (_mesh)
        self._sliced = False  # log() was called: this writer's close() writes the Custom Scalars layout
        self._informative: set[str] = set()  # scalar tags with a finite value other than 0 (charts with data)
        self._described: set[str] = set()  # tags whose description is written (on their first summary)
        if run_name is not None and not isinstance(run_name, str):
            raise TypeError(f"`run_name` should be None or a str. Received {run_name!r}")
        self.run_name = run_name or _run_name(self.log_dir)
        """The run's name in the image titles."""

    @property
    def log_dir(self) -> str:
        return str(self.writer.get_logdir())

    def tag(self, name: str) -> str:
        """The full tag of an item of :data:`TAGS` (or of any name under the prefix)."""
        return f"{self.prefix}/{name}"

    def _full_tag(self, tag: str) -> str:
        """A tag with a ``/`` is taken as it is; a bare name goes under the prefix."""
        return tag if "/" in tag else self.tag(tag)

    # -- summaries with their description ----------------------------------------------------------------------
    def _add(self, summary: Any, step: int | None, kind: str | None = None) -> None:
        """Write ``summary``; on a tag's first write, with its description.

        ``kind`` (``"scalars"``/``"images"``) marks an old-style value (``simple_value``, ``image``) with its plugin
        and data class too: TensorBoard's fast loader (the Rust data server) keeps a first metadata verbatim only when
        it names a data class, else blanks it, description included (``SummaryValue::initial_metadata``)."""
        from tensorboard.compat.proto.summary_pb2 import DATA_CLASS_BLOB_SEQUENCE, DATA_CLASS_SCALAR

        for value in summary.value:
            key = value.tag
            if key in self._described:
                continue
            self._described.add(key)
            description = describe(value.metadata.display_name or key, self.prefix)
            if description is not None:
                value.metadata.summary_description = description
            if kind is not None:
                value.metadata.plugin_data.plugin_name = kind
                value.metadata.data_class = DATA_CLASS_SCALAR if kind == "scalars" else DATA_CLASS_BLOB_SEQUENCE
        file_writer = self.writer.file_writer
        if file_writer is None:
            raise RuntimeError("the SummaryWriter is closed")
        file_writer.add_summary(summary, None if step is None else int(step))

    def scalar(self, tag: str, value: float, step: int) -> None:
        """Write a scalar; ``tag`` is a name under the prefix (``"skipped"``) or a full tag."""
        from torch.utils.tensorboard.summary import scalar

        full = self._full_tag(tag)
        if math.isfinite(float(value)) and float(value) != 0.0:
            self._informative.add(full)
        self._add(scalar(full, float(value)), step, kind="scalars")

    def text(self, tag: str, text: str, step: int) -> None:
        """Write a text (TensorBoard's Text tab shows it as markdown under ``<tag>``)."""
        from torch.utils.tensorboard.summary import text as text_summary

        summary = text_summary(self._full_tag(tag), str(text))
        for value in summary.value:  # the text plugin's tag is "<tag>/text_summary": describe it by <tag>
            value.metadata.display_name = self._full_tag(tag)
        self._add(summary, step)

    def image(self, tag: str, image: np.ndarray, step: int) -> None:
        """Write an (H, W, 3) ``uint8`` image."""
        from torch.utils.tensorboard.summary import image as image_summary

        self._add(image_summary(self._full_tag(tag), image, dataformats="HWC"), step, kind="images")

    def mesh(self, tag: str, mesh: dict[str, np.ndarray], step: int) -> None:
        """Write a mesh of :func:`landscape_gym.plotting.mesh_data` (the mesh plugin's three tensors)."""
        from torch.utils.tensorboard.summary import mesh as mesh_summary

        full = self._full_tag(tag)
        self._add(mesh_summary(full, vertices=mesh["vertices"], colors=mesh["colors"], faces=mesh["faces"],
                               config_dict=_mesh_view(mesh["vertices"]), display_name=full,
                               description=describe(full, self.prefix)),
                  step)

    def log_layout(self, tags: Any = None) -> None:
        """Write the Custom Scalars layout (:func:`custom_scalars_layout`): the charts with data in ``tags`` (default:
        the scalars of the run's folder with a finite value other than 0, this writer's and any other's); done by
        :meth:`close` anyway."""
        self._layout_pending = False
        self.writer.add_custom_scalars(custom_scalars_layout(self.prefix, self._tags_with_data()
                                                             if tags is None else tags))

    def _tags_with_data(self) -> set[str]:
        """This writer's informative scalar tags and those of the other event files of its folder (a background
        worker's, SB3's): a tag with a finite value other than 0."""
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

        self.writer.flush()
        tags = set(self._informative)
        ea = EventAccumulator(self.log_dir, size_guidance={"scalars": 0, "images": 1, "tensors": 1,
                                                           "histograms": 1, "audio": 1})
        ea.Reload()
        for tag in ea.Tags().get("scalars", []):
            if tag not in tags and any(math.isfinite(e.value) and e.value != 0.0 for e in ea.Scalars(tag)):
                tags.add(tag)
        return tags

    def _has_layout(self) -> bool:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
        from tensorboard.plugins.custom_scalar import metadata

        ea = EventAccumulator(self.log_dir, size_guidance={"scalars": 1, "images": 1, "tensors": 0})
        ea.Reload()
        return metadata.CONFIG_SUMMARY_TAG in ea.Tags().get("tensors", [])

    def _write_hparams_run(self, summaries: list[tuple[Any, int | None]]) -> None:
        """Write ``(summary, step)`` pairs into ``<log_dir>/hparams`` (:data:`HPARAMS_RUN`) with a writer of their
        own, closed at once (they come once or twice a run; nothing is left open when the run's writer is closed
        first, or shared)."""
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(log_dir=os.path.join(self.log_dir, HPARAMS_RUN))
        try:
            file_writer = writer.file_writer
            assert file_writer is not None  # a new SummaryWriter has its file writer
            for summary, step in summaries:
                file_writer.add_summary(summary, step)
        finally:
            writer.close()

    # -- landscapes --------------------------------------------------------------------------------------------
    def log(self, landscape: Landscape, step: int, *, eval_seconds: float | None = None,
            title: str | None = None, extra_scalars: dict[str, float] | None = None) -> dict[str, float]:
        """Write the image, the mesh and the scalars of ``landscape`` at ``step``; returns the scalars (those of
        :func:`landscape_scalars` and ``extra_scalars``)."""
        step = int(step)
        scalars = {**landscape_scalars(landscape, eval_seconds), **(extra_scalars or {})}
        for name, value in scalars.items():
            self.scalar(name, value, step)
        self._sliced = True
        limits = self.color_scale.update(landscape)
        if self.log_image:
            self._figure(image_tag("slice", self.prefix), landscape, step, title, limits)
        if self.log_mesh:
            self._mesh("mesh", landscape, step, limits)
        self.writer.flush()
        return scalars

    def _mesh(self, name: str, landscape: Landscape, step: int, limits: tuple[float, float] | None) -> None:
        """The slice's mesh: colours on the run's colour limits, heights on one scale over the run (fixed by the
        first mesh: its limits' low end at height 0, their range as tall as its grid is wide), so a height is one
        value at every step (a value past the first limits rises above or sinks below that box)."""
        from landscape_gym.plotting import mesh_data
        from landscape_gym.plotting.color_scale import value_range

        if self._mesh_frame is None:
            lo, hi = limits if limits is not None else (value_range(landscape) or (0.0, 1.0))
            hi = hi if hi > lo else lo + 1.0
            width = float(max(np.ptp(landscape.alpha), np.ptp(landscape.beta)))
            self._mesh_frame = ((float(lo), float(hi)), width / (float(hi) - float(lo)))
        height_limits, z_scale = self._mesh_frame
        self.mesh(name, mesh_data(landscape, z_scale=z_scale, color_limits=limits, height_limits=height_limits), step)

    def title(self, landscape: Landscape, step: int, title: str | None = None) -> str:
        """An image's title, three lines: the run and ``title`` (what was sliced), the step and the center, the
        plane and its extent in words (:func:`plane_words`)."""
        from landscape_gym.plotting.style import center_label

        head = f"{self.run_name}: {title}" if title else self.run_name
        return f"{head}\nstep {int(step):,}, centered on the {center_label(landscape)}\n{plane_words(landscape)}"

    def log_final(self, landscape: Landscape, step: int, *, title: str | None = None) -> dict[str, float]:
        """Write the final slice: the image ``Landscape/slice_final``, the mesh ``landscape/mesh_final``, its
        numbers as one table (``Landscape/summary``, the Text tab) and the HParams tab's metrics
        (``result/final_center_value``, ``result/final_best_value``, ``result/final_kappa_2d``); returns the
        numbers.

        The image and the mesh are on the run's colour scale (with ``"running"``, the final slice widens it too);
        no chart per number, which would be one dot each."""
        step = int(step)
        scalars = landscape_scalars(landscape)
        limits = self.color_scale.update(landscape)
        self._figure(image_tag(FINAL_SLICE_TAG, self.prefix), landscape, step, title, limits)
        if self.log_mesh:
            self._mesh("mesh_final", landscape, step, limits)
        facts = {"run": self.run_name, "step": f"{step:,}", "what": title or "final slice",
                 "center": center_label_of(landscape), "plane": plane_words(landscape),
                 "grid": f"{landscape.values.shape[0]} x {landscape.values.shape[1]} points"}
        self.text(image_tag(SUMMARY_TAG, self.prefix),
                  summary_markdown(scalars, title=f"Final slice of {self.run_name}", facts=facts, prefix=self.prefix),
                  step)
        self.log_results({FINAL_SCALAR_PREFIX.removeprefix("result/") + k: scalars[k]
                          for k in ("center_value", "best_value", "kappa_2d")}, step)
        self.writer.flush()
        return scalars

    def log_results(self, results: dict[str, float], step: int) -> None:
        """Write final results (``{"best_return": 122.7}``) as ``result/<name>`` beside the HParams entry
        (:data:`HPARAMS_RUN`): the HParams tab's metrics (:data:`RESULT_TAGS` name those the CLI writes)."""
        from tensorboard.compat.proto.summary_pb2 import DATA_CLASS_SCALAR
        from torch.utils.tensorboard.summary import scalar

        summaries: list[tuple[Any, int | None]] = []
        for name, value in results.items():
            tag = f"result/{name}"
            summary = scalar(tag, float(value))
            for v in summary.value:  # described, and named a scalar for the fast loader (see _add)
                v.metadata.summary_description = describe(tag, self.prefix) or ""
                v.metadata.plugin_data.plugin_name = "scalars"
                v.metadata.data_class = DATA_CLASS_SCALAR
            summaries.append((summary, int(step)))
        self._write_hparams_run(summaries)

    def log_path(self, path_slice: Any, step: int, *, name: str = "path", title: str | None = None) -> None:
        """Write an optimizer's path on its slice (a :class:`~landscape_gym.runs.path_slice.PathSlice`) as the image
        ``name`` (one of :data:`PATH_TAGS`): every snapshot at its projection, filled by its off-plane distance."""
        from landscape_gym.plotting.path import path_image

        if name not in PATH_TAGS:
            raise ValueError(f"`name` should be one of {PATH_TAGS}. Received {name!r}")
        self.image(image_tag(name, self.prefix), path_image(path_slice.landscape, path_slice.projection, title),
                   int(step))
        self.writer.flush()

    def log_line(self, line: Any, step: int, *, name: str = "path_line", title: str | None = None) -> None:
        """Write a 1D line (a :class:`~landscape_gym.analysis.lines.Line`) with its cliffs as the image ``name``."""
        from landscape_gym.plotting import figure_to_array
        from landscape_gym.plotting.lines import line_figure

        fig = line_figure(line, title=title, size=(8.4, 5.0))
        self.image(image_tag(name, self.prefix), figure_to_array(fig), int(step))
        fig.clear()
        self.writer.flush()

    def _figure(self, name: str, landscape: Landscape, step: int, title: str | None,
                limits: tuple[float, float] | None) -> None:
        """The slice's image on the run's colour scale (gaps to the best value on a log scale: ``color_limits``)."""
        from landscape_gym.plotting import ColorMapping, choose_scale, figure_to_array, slice_figure

        finite = bool(np.isfinite(landscape.values).any())
        self.image_scale = self.image_scale or (choose_scale([landscape]) if finite else None)
        scale = self.image_scale or "linear"
        if scale == "log" and limits is not None:
            if finite and (self._gap_floor is None or self.color_scale.mode == "running"):  # see `color_limits`
                self._gap_floor = min(ColorMapping.over([landscape], "log").levels[0], self._gap_floor or math.inf)
            top = float(limits[1] - limits[0])
            gap = self._gap_floor
            limits = (gap if gap and gap < top else top * 1e-3, top)
        size = self.figure_size or (None if self.surface else _TB_FIGURE_SIZE)
        fig = slice_figure(landscape, self.title(landscape, step, title), surface=self.surface, scale=scale,
                           size=size, dpi=self.dpi, color_limits=limits)
        self.image(name, figure_to_array(fig), step)
        fig.clear()

    def log_hparams(self, hparams: dict[str, Any]) -> None:
        """Write ``hparams`` for the HParams tab, in ``<log_dir>/hparams`` (:data:`HPARAMS_RUN`): the session start
        alone (no ``experiment`` summary), so the tab's columns are the union of every run's hyperparameters and its
        metrics the final results there (:meth:`log_results`, :meth:`log_final`).

        Values that are not numbers, strings or booleans are written as their ``str``."""
        from torch.utils.tensorboard.summary import hparams as hparams_summary

        clean = {str(k): _hparam_value(v) for k, v in hparams.items()}
        _experiment, session_start, _session_end = hparams_summary(clean, {})
        self._write_hparams_run([(session_start, None)])

    def flush(self) -> None:
        """Flush the event files."""
        self.writer.flush()

    def close(self) -> None:
        """Write the Custom Scalars layout (when this writer logged slices and the folder has none), flush, and
        close the writer if this object made it."""
        if self._layout_pending and self._sliced and self.writer.file_writer is not None:
            try:
                if not self._has_layout():
                    self.log_layout()
            except Exception as err:  # a layout is a convenience: never lose the run's close to it
                import warnings

                from .faults import LandscapeWarning

                warnings.warn(f"Custom Scalars layout not written: {err}", LandscapeWarning, stacklevel=2)
        self.writer.flush()
        if self._owned:
            self.writer.close()
