"""LandscapeCallback's analytics: Hessian planes, health probes, per-point diagnostics and the optimizer's path.

Each number the callback logs is recomputed here from the snapshot it saved (``actor_parameters.npy``) with the
library functions on a fresh objective: determinism makes them agree.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import PPO
from tensorboard.backend.event_processing.event_accumulator import IMAGES, SCALARS, EventAccumulator

import landscape_gym  # noqa: F401  (registers the pendulum)
from landscape_gym.analysis.curvature import hvp
from landscape_gym.analysis.health import probe_health
from landscape_gym.callbacks import LandscapeCallback, LandscapeWarning
from landscape_gym.grid.landscape import load_landscape
from landscape_gym.objectives.policy import SB3PolicyObjective
from landscape_gym.runs.path_slice import load_path

PENDULUM = "landscape_gym/InvertedPendulum-v0"


def _events(run_dir: Path) -> EventAccumulator:
    acc = EventAccumulator(str(run_dir), size_guidance={SCALARS: 0, IMAGES: 0})
    acc.Reload()
    return acc


def _linear_ppo(env: str = "Pendulum-v1") -> PPO:
    """A linear policy (3 weights, 1 bias): a Hessian of 4 x 4, cheap to take by finite differences."""
    return PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu",
               policy_kwargs=dict(net_arch=[]))


def _scalar(acc: EventAccumulator, name: str) -> list[tuple[int, float]]:
    return [(e.step, e.value) for e in acc.Scalars(f"landscape/{name}")]


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_hessian_planes_follow_the_policy_and_log_its_spectrum(tmp_path, mode):
    model = _linear_ppo()
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, log_dir=tmp_path,
                           save_model=False, mode=mode, directions="hessian", extent=0.5)
    model.learn(128, callback=cb)
    acc = _events(tmp_path)
    kappas = _scalar(acc, "hessian_kappa")
    # the start slice (step 0); at step 64 PPO has not updated yet (a duplicate, skipped); the end slice (128)
    assert [s for s, _ in kappas] == [0, 128]
    check = SB3PolicyObjective(model, "Pendulum-v1", max_steps=20)
    for (step, kappa), folder in zip(kappas, cb.snapshots, strict=True):
        assert folder.name == f"step-{step:09d}"
        ls = load_landscape(folder / "landscape")
        center = np.load(folder / "actor_parameters.npy")
        assert ls.plane.kind == "eigenvector" and ls.metadata["plane_kind"] == "eigenvector"
        # the dense Hessian by the same finite differences, independently decomposed
        hess = hvp(check, center, np.eye(check.dim))
        lam = np.linalg.eigvalsh(0.5 * (hess + hess.T))
        ends = sorted((abs(lam[0]), abs(lam[-1])))  # κ of the extreme eigenvalues (a lower bound if indefinite)
        assert kappa == pytest.approx(ends[1] / ends[0], rel=0.01)
        # u along the largest |curvature|: the slice's second difference along u is that eigenvalue
        u = ls.plane.u
        assert abs(u @ (0.5 * (hess + hess.T)) @ u) == pytest.approx(np.abs(lam).max(), rel=1e-3)
    check.close()


def test_health_probes_and_diagnostics_are_logged_per_slice(tmp_path):
    model = _linear_ppo(PENDULUM)
    cb = LandscapeCallback(PENDULUM, every_timesteps=64, resolution=3, max_steps=30, log_dir=tmp_path,
                           save_model=False, mode="sync", health=("gradient_line", "curvature"))
    model.learn(128, callback=cb)
    acc = _events(tmp_path)
    check = SB3PolicyObjective(model, PENDULUM, max_steps=30)
    last = np.load(cb.snapshots[-1] / "actor_parameters.npy")
    expected = probe_health(check, last, probes=("gradient_line", "curvature"))
    check.close()
    for name, value in expected.items():
        logged = _scalar(acc, name)
        assert [s for s, _ in logged] == [0, 128], name  # the start and the end slice (64: a duplicate of 0)
        assert logged[-1][1] == pytest.approx(value, rel=1e-5, nan_ok=True), name
    # the inverted pendulum falls: its slices' episodes terminate early, and the diagnostics say so
    ls = load_landscape(cb.snapshots[-1] / "landscape")
    (_, terminated), = _scalar(acc, "mean_terminated")[-1:]
    assert terminated == pytest.approx(float(np.mean(ls.diagnostics["terminated"])))
    (_, length), = _scalar(acc, "mean_length")[-1:]
    assert length == pytest.approx(float(np.mean(ls.diagnostics["length"]))) and 0 < length <= 30
    for name in ("roughness", "local_optima_blurred"):
        assert len(_scalar(acc, name)) == 2
    assert cb.history["gradient_cliffs"][-1] == pytest.approx(expected["gradient_cliffs"], nan_ok=True)


def test_the_path_is_kept_and_drawn_at_the_end(tmp_path):
    model = _linear_ppo()
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, log_dir=tmp_path,
                           save_model=False, mode="sync", path=True, path_every=32)
    model.learn(256, callback=cb)
    snapshots, steps = load_path(cb.save_dir / "path.npz")
    assert steps.tolist() == [0, 32, 64, 96, 128, 160, 192, 224, 256]  # where learn() starts, every 32, its end
    # the path ends with the trained policy, and so does the end slice (step 256, taken after PPO's last update)
    np.testing.assert_array_equal(snapshots[-1], cb.objective.snapshot())
    np.testing.assert_array_equal(snapshots[-1], np.load(cb.snapshots[-1] / "actor_parameters.npy"))
    for stem in ("path_pca", "path_random", "path_line"):
        assert (cb.save_dir / f"{stem}.png").stat().st_size > 0
    report = cb.path.report
    assert set(report.slices) == {"pca", "random"}
    # the path's final point is named for what it is: the trained policy (its star, the line's end)
    assert {ps.landscape.metadata["center"] for ps in report.slices.values()} == {"trained policy"}
    assert [name for _, name in report.line.landmarks] == ["first snapshot", "trained policy"]
    # the random plane is the run's own (filter-normalized) plane moved to the final snapshot
    np.testing.assert_allclose(report.slices["random"].plane.u, cb.plane.u)
    np.testing.assert_array_equal(report.slices["random"].plane.center, snapshots[-1])
    # PPO updates once per 64-step rollout: the path holds 5 distinct points, more than a plane holds exactly
    np.testing.assert_array_equal(snapshots[0], snapshots[1])  # steps 0 and 32: the same, not yet updated policy
    assert report.slices["pca"].projection.distance.max() > 0 and report.slices["pca"].projection.captured_variance < 1
    images = _events(tmp_path).Tags()["images"]
    assert {"Landscape/slice_path", "Landscape/slice_path_random", "Landscape/slice_path_line"} <= set(images)


def test_bad_analytics_arguments_name_the_argument():
    with pytest.raises(ValueError, match="`directions`"):
        LandscapeCallback("Pendulum-v1", directions="pca")
    with pytest.raises(ValueError, match="`health`"):
        LandscapeCallback("Pendulum-v1", health=("cliffs",))
    with pytest.raises(ValueError, match="`path_every`"):
        LandscapeCallback("Pendulum-v1", path=True, path_every=0)
    with pytest.raises(ValueError, match="`path_every`"):
        LandscapeCallback("Pendulum-v1", path_every=-3)
    with pytest.raises(ValueError, match="`hessian_options` is for Hessian planes"):
        LandscapeCallback("Pendulum-v1", hessian_options={"maxiter": 3})
    with pytest.raises(ValueError, match="`health` should be a probe name"):
        LandscapeCallback("Pendulum-v1", health=3)


def test_a_resumed_run_goes_on_with_its_path_on_cadence(tmp_path):
    model = _linear_ppo()
    options = dict(every_timesteps=64, resolution=3, max_steps=20, log_dir=tmp_path, save_model=False, mode="sync",
                   path=True, path_every=32)
    first = LandscapeCallback("Pendulum-v1", **options)
    model.learn(128, callback=first)
    state = first.state_dict()
    second = LandscapeCallback("Pendulum-v1", **options)
    second.load_state_dict(state)
    model.learn(128, callback=second, reset_num_timesteps=False)
    assert second.path.steps == [0, 32, 64, 96, 128, 160, 192, 224, 256]  # no extra point off the cadence
    np.testing.assert_array_equal(np.stack(second.path.snapshots[:5]), np.stack(first.path.snapshots))
    snapshots, steps = load_path(second.save_dir / "path.npz")
    assert steps.tolist() == second.path.steps and len(snapshots) == 9


def test_a_path_that_never_moves_is_reported_not_drawn(tmp_path):
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                learning_rate=0.0, policy_kwargs=dict(net_arch=[]))  # updates that change nothing
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, log_dir=tmp_path,
                           save_model=False, mode="async", path=True, path_every=16)
    with pytest.warns(LandscapeWarning, match="optimizer's path cannot be drawn"):
        model.learn(128, callback=cb)
    assert cb.path.report is not None and set(cb.path.report.skipped) == {"pca", "random", "line"}
    assert cb.faults.by_reason["path"] == 3 and not (cb.save_dir / "path_pca.png").exists()
    assert (cb.save_dir / "path.npz").exists()
