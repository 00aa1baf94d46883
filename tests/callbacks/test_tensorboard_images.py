"""The slice images and meshes the TensorBoard writer logs: RGB arrays of the size asked for (840 px wide by
default), read back from the event files, titled with the run, step, plane and extent within the image, on one
colour scale per run (on a log scale too), meshes on one height scale per run, the scale option checked."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from landscape_gym.callbacks.tensorboard import LandscapeTensorBoardWriter
from landscape_gym.grid.planes import random_plane
from landscape_gym.grid.slicing import take_slice
from landscape_gym.objectives.synthetic import IllConditionedQuadratic

pytest.importorskip("tensorboard")
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402


def _slices(extents=(1.0, 2.0)):
    f = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
    plane = random_plane(np.ones(4) * 3, seed=0, normalization="unit")
    return [take_slice(f, plane, extent=e, resolution=9, center_name="policy").landscape for e in extents]


class Recorder(LandscapeTensorBoardWriter):
    """The writer, keeping every image it writes."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.images: list[np.ndarray] = []

    def image(self, tag, image, step):
        self.images.append(image)
        super().image(tag, image, step)


def _images(log_dir) -> dict[str, list[np.ndarray]]:
    ea = EventAccumulator(str(log_dir), size_guidance={"images": 0})
    ea.Reload()
    return {tag: [np.asarray(Image.open(io.BytesIO(e.encoded_image_string))) for e in ea.Images(tag)]
            for tag in ea.Tags()["images"]}


def test_the_images_are_rgb_arrays_of_the_size_asked_for(tmp_path):
    first, second = _slices()
    w = Recorder(tmp_path / "default", color_limits="running")
    w.log(first, 1)
    w.log_final(second, 2, title="final")
    w.close()
    # The contours alone, 8.4 x 6.4 in at 100 dpi: 840 px wide, the title's three lines legible at full size.
    assert all(img.dtype == np.uint8 and img.shape == (640, 840, 3) for img in w.images)
    read = _images(tmp_path / "default")
    assert set(read) == {"Landscape/slice", "Landscape/slice_final"}
    assert read["Landscape/slice"][0].shape[:2] == (640, 840)

    both = Recorder(tmp_path / "surface", surface=True)  # contours and 3D surface, 8 x 3.6 in
    both.log(first, 1)
    small = Recorder(tmp_path / "small", figure_size=(6.0, 3.0), dpi=50)
    small.log(first, 1)
    for w in (both, small):
        w.close()
    assert both.images[0].shape == (360, 800, 3) and small.images[0].shape == (150, 300, 3)


def test_a_log_scale_keeps_one_scale_over_the_run(tmp_path, monkeypatch):
    import landscape_gym.plotting as plotting

    drawn = []
    real = plotting.slice_figure

    def spy(landscape, title=None, **kwargs):
        drawn.append((kwargs["scale"], kwargs["color_limits"]))
        return real(landscape, title, **kwargs)

    monkeypatch.setattr(plotting, "slice_figure", spy)
    first, second = _slices()
    w = LandscapeTensorBoardWriter(tmp_path, color_limits="first", scale="auto", log_mesh=False)
    for step, ls in enumerate((first, second)):
        w.log(ls, step)
    w.close()
    assert w.image_scale in ("log", "linear")
    assert {scale for scale, _ in drawn} == {w.image_scale}  # "auto" decided once, on the first slice
    log = LandscapeTensorBoardWriter(tmp_path / "log", color_limits="first", scale="log", log_mesh=False)
    drawn.clear()
    for step, ls in enumerate((first, second)):
        log.log(ls, step)
    log.close()
    (scale_a, (lo_a, hi_a)), (scale_b, (lo_b, hi_b)) = drawn
    assert scale_a == scale_b == "log" and (lo_a, hi_a) == (lo_b, hi_b)  # the first slice's gaps, kept
    lo, hi = log.color_scale.limits
    assert 0 < lo_a < hi_a == pytest.approx(hi - lo)


@pytest.mark.parametrize("bad", ["lin", "LOG", None])
def test_a_bad_scale_is_refused_naming_the_choices(tmp_path, bad):
    with pytest.raises(ValueError, match=r"`scale` should be one of \('linear', 'log', 'symlog', 'auto'\)"):
        LandscapeTensorBoardWriter(tmp_path, scale=bad)


def test_the_title_names_run_step_plane_and_extent_and_fits_in_the_image(tmp_path):
    from landscape_gym.plotting import slice_figure

    first, _ = _slices()
    (tmp_path / "ppo_halfcheetah_s0" / ".hydra").mkdir(parents=True)  # a CLI run folder: named by it
    w = LandscapeTensorBoardWriter(tmp_path / "ppo_halfcheetah_s0" / "tb" / "ppo_1")
    title = w.title(first, 12345, "CMA-ES trajectory:HalfCheetah-v5:actions:H100, generation 105")
    w.close()
    plain = LandscapeTensorBoardWriter(tmp_path / "runs" / "tb" / "PPO_1")  # no .hydra above: the folder's own name
    plain.close()
    assert plain.run_name == "PPO_1"
    head, step, plane = title.split("\n")
    assert head.startswith("ppo_halfcheetah_s0: CMA-ES") and step.startswith("step 12,345, centered on the")
    assert "random plane" in plane and "from −1 to 1 times the directions" in plane and "unit-length" in plane
    fig = slice_figure(first, title * 2, surface=False, size=(8.4, 6.4), dpi=100)  # long lines wrap, never cut
    fig.canvas.draw()
    box, page = fig._suptitle.get_window_extent(), fig.bbox
    assert page.x0 <= box.x0 and box.x1 <= page.x1 and box.y1 <= page.y1


def test_meshes_share_one_height_scale_over_the_run(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    first, second = _slices()  # the second spans a wider range of values
    w = LandscapeTensorBoardWriter(tmp_path, color_limits="first", log_image=False, log_mesh=True)
    w.log(first, 1)
    w.log(second, 2)
    w.log_final(second, 3)
    lo, hi = w.color_scale.limits  # "first": the first slice's range
    w.close()
    ea = EventAccumulator(str(tmp_path), size_guidance={"tensors": 0})
    ea.Reload()
    width = float(np.ptp(first.alpha))
    for tag, ls in (("landscape/mesh_VERTEX", first), ("landscape/mesh_VERTEX", second),
                    ("landscape/mesh_final_VERTEX", second)):
        events = ea.Tensors(tag)
        event = events[0] if ls is first or "final" in tag else events[1]
        from tensorboard.util import tensor_util

        heights = tensor_util.make_ndarray(event.tensor_proto)[0, :, 1]
        # The first mesh's frame: lo at height 0, hi as high as its grid is wide; a value has one height throughout.
        expected = (ls.values.ravel() - lo) * width / (hi - lo)
        np.testing.assert_allclose(heights, expected, rtol=1e-5, atol=1e-6)


def test_no_mesh_by_default(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    first, _ = _slices()
    w = LandscapeTensorBoardWriter(tmp_path)
    w.log(first, 1)
    w.log_final(first, 2)
    w.close()
    ea = EventAccumulator(str(tmp_path))
    ea.Reload()
    assert not [t for t in ea.Tags()["tensors"] if "mesh" in t]
    assert set(ea.Tags()["images"]) == {"Landscape/slice", "Landscape/slice_final"}
