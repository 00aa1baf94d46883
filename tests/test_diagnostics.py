"""Per-point diagnostics of policy and trajectory landscapes (landscape_gym.objectives.diagnostics and its users).

The episode statistics are checked against numbers derived independently of the rollout code: two tiny envs whose
episode lengths follow in closed form from the actions (a trap that terminates an open-loop sequence where an
action exceeds a threshold; a walk to a goal whose step size the policy's action sets, from a seeded start), and
numpy's std on the same returns. Also: the values stay bit for bit those of ``objective(X)``, a landscape
resumed from its chunks keeps its diagnostics, files round-trip, and files and chunks without diagnostics load.
"""

from __future__ import annotations

import json
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from landscape_gym.grid.chunk_store import ChunkStore
from landscape_gym.grid.landscape import Landscape, evaluate, load_landscape
from landscape_gym.grid.planes import Plane, plane_from_directions, random_plane
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.diagnostics import (
    LABELS,
    POINT_STATISTICS,
    GridStatistics,
    check_diagnostics,
    point_statistics,
    split_rows,
    summarize,
)
from landscape_gym.objectives.synthetic import IllConditionedQuadratic

H = 6  # trap horizon
TRAP_AT = 0.5  # an action above it terminates the trap episode at that step
TRAP_REWARD = 2.0
GOAL, WALK_STEPS, WALK_REWARD = 8, 5, 0.5


# -- the envs --------------------------------------------------------------------------------------------------
class Trap(gym.Env):
    """Reward 2 per step; terminates at the first step whose action exceeds 0.5; fixed initial state."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1), {}

    def step(self, action):
        self.t += 1
        return np.array([float(self.t)]), TRAP_REWARD, bool(float(np.asarray(action).ravel()[0]) > TRAP_AT), False, {}


def make_trap() -> gym.Env:
    return TimeLimit(Trap(), max_episode_steps=H)


class Walk(gym.Env):
    """Starts at s0 in {0, 1, 2} (the reset seed's draw, observed); each step adds 2 if the action is positive,
    else 1; terminates once s >= 8; reward 0.5 per step. The observation stays [s0], so a deterministic policy
    takes one action per episode and the length is ceil((8 - s0) / step)."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(0.0, 3.0, (1,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.s0 = self.s = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s0 = self.s = int(self.np_random.integers(0, 3))
        return np.array([self.s0], np.float32), {}

    def step(self, action):
        self.s += 2 if float(np.asarray(action).ravel()[0]) > 0 else 1
        return np.array([self.s0], np.float32), WALK_REWARD, self.s >= GOAL, False, {}


def make_walk() -> gym.Env:
    return TimeLimit(Walk(), max_episode_steps=WALK_STEPS)


def walk_start(seed: int) -> int:
    return int(Walk().reset(seed=seed)[0][0])


# -- fixtures --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def trap():
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    f = TrajectoryObjective(make_trap, horizon_steps=H)
    yield f
    f.close()


@pytest.fixture(scope="module")
def trap_plane() -> Plane:  # alpha moves the action of step 2, beta the action of step 4
    return plane_from_directions(np.zeros(H), np.eye(H)[2], np.eye(H)[4])


@pytest.fixture(scope="module")
def walk():
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.objectives.policy import SB3PolicyObjective

    torch.manual_seed(0)
    model = PPO("MlpPolicy", make_walk(), policy_kwargs={"net_arch": [4]}, n_steps=64, batch_size=64, device="cpu",
                seed=0)
    f = SB3PolicyObjective(model, make_walk, n_episodes=4, max_steps=WALK_STEPS, seed=3)
    yield f
    f.close()


# -- the pure functions ----------------------------------------------------------------------------------------
def test_point_statistics_match_numpy_on_the_same_returns():
    rng = np.random.default_rng(0)
    k, n = 4, 5
    returns = rng.normal(size=(k, n))
    lengths = rng.integers(1, 100, size=(k, n))
    terminated = rng.random((k, n)) < 0.5
    s = point_statistics(returns.ravel(), lengths.ravel(), terminated.ravel(), k)
    assert list(s) == list(POINT_STATISTICS)
    np.testing.assert_allclose(s["std"], np.std(returns, axis=1, ddof=1), rtol=1e-14)
    np.testing.assert_allclose(s["stderr"], np.std(returns, axis=1, ddof=1) / math.sqrt(n), rtol=1e-14)
    np.testing.assert_array_equal(s["length"], lengths.mean(axis=1))
    np.testing.assert_array_equal(s["terminated"], terminated.mean(axis=1))
    np.testing.assert_array_equal(s["steps"], lengths.sum(axis=1))
    assert all(v.dtype == np.float64 and v.shape == (k,) for v in s.values())


def test_one_episode_has_no_spread_zero_when_identical_nan_otherwise():
    args = ([1.0, 2.0], [3, 4], [True, False], 2)
    assert np.isnan(point_statistics(*args)["std"]).all() and np.isnan(point_statistics(*args)["stderr"]).all()
    exact = point_statistics(*args, identical=True)
    assert exact["std"].tolist() == [0.0, 0.0] and exact["stderr"].tolist() == [0.0, 0.0]
    bad = point_statistics([1.0, np.inf, 2.0, 4.0], [1, 1, 1, 1], [False] * 4, 2)
    assert np.isnan(bad["std"][0]) and bad["std"][1] == pytest.approx(math.sqrt(2))


def test_point_statistics_refuse_bad_input():
    with pytest.raises(ValueError, match="`returns`"):
        point_statistics([1.0, 2.0, 3.0], [1, 1, 1], [True] * 3, 2)
    with pytest.raises(ValueError, match="same number of episodes"):
        point_statistics([1.0, 2.0], [1, 1, 1, 1], [True] * 2, 2)
    with pytest.raises(ValueError, match="`k`"):
        point_statistics([1.0], [1], [True], True)
    with pytest.raises(ValueError, match="`identical`"):
        point_statistics([1.0], [1], [True], 1, identical=1)


def test_summary_of_constructed_diagnostics():
    d = {"length": np.array([[10.0, 30.0], [np.nan, 20.0]]), "terminated": np.array([[1.0, 0.0], [0.5, 0.5]]),
         "std": np.full((2, 2), 2.0), "stderr": np.array([[1.0, 3.0], [np.nan, 2.0]]),
         "steps": np.array([[10.0, 30.0], [np.nan, 20.0]])}
    plane = plane_from_directions(np.zeros(2), [1.0, 0.0], [0.0, 1.0])
    ls = Landscape(np.array([[0.0, 4.0], [1.0, 2.0]]), [-1.0, 1.0], [-1.0, 1.0], plane, diagnostics=d)
    s = summarize(ls)
    assert s == {"mean_length": 20.0, "mean_terminated": 0.5, "mean_std": 2.0, "mean_stderr": 2.0,
                 "max_stderr": 3.0, "total_steps": 60.0, "relative_stderr": 0.5}
    assert "relative_stderr" not in summarize(d) and summarize({}) == {}
    assert np.isnan(summarize({"stderr": np.full((1, 1), np.nan)})["mean_stderr"])
    with pytest.raises(ValueError, match="`source`"):
        summarize([1.0])


def test_rows_and_checks():
    values, stats = split_rows(np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]), 2)
    assert values.tolist() == [1.0, 4.0] and stats.tolist() == [[2.0, 3.0], [5.0, 6.0]]
    with pytest.raises(ValueError, match="`rows`"):
        split_rows(np.zeros((2, 4)), 2)
    with pytest.raises(ValueError, match="`diagnostics"):
        check_diagnostics({"length": np.zeros(3)}, (2, 2))
    with pytest.raises(ValueError, match="identifiers"):
        check_diagnostics({"a b": np.zeros((2, 2))}, (2, 2))
    assert set(LABELS) == set(POINT_STATISTICS)


# -- the objective protocol ------------------------------------------------------------------------------------
def test_objectives_without_statistics_need_nothing():
    f = IllConditionedQuadratic(dim=3, k=1, eps=0.1)
    X = np.random.default_rng(0).normal(size=(4, 3))
    values, stats = f.evaluate_with_diagnostics(X)
    assert stats == {} and f.diagnostic_names == ()
    np.testing.assert_array_equal(values, f(X))
    ls = evaluate(f, random_plane(f.center, seed=0), 1.0, 3)
    assert ls.diagnostics == {}


def test_a_wrong_set_of_statistics_is_a_runtime_error():
    class Wrong(Objective):
        diagnostic_names = ("length",)

        def __init__(self):
            super().__init__(dim=1, center=np.zeros(1), sense="min", name="wrong")

        def _evaluate(self, X):
            return X[:, 0]

        def _evaluate_with_diagnostics(self, X):
            return X[:, 0], {"steps": X[:, 0]}

    with pytest.raises(RuntimeError, match="length"):
        Wrong().evaluate_with_diagnostics(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="`X`"):
        Wrong().evaluate_with_diagnostics(np.zeros(1))


# -- a trajectory landscape ------------------------------------------------------------------------------------
def trap_expected(alpha: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form lengths and termination flags of the trap grid (actions 2 and 4 set by alpha and beta)."""
    a, b = np.meshgrid(alpha, beta, indexing="ij")
    length = np.where(a > TRAP_AT, 3, np.where(b > TRAP_AT, 5, H)).astype(float)
    return length, (length < H).astype(float)


def test_the_landscape_of_a_trajectory_records_closed_form_lengths(trap, trap_plane):
    ls = evaluate(trap, trap_plane, 1.0, 9, batch_size=7)
    length, terminated = trap_expected(ls.alpha, ls.beta)
    assert 0 < terminated.mean() < 1  # both endings occur
    np.testing.assert_array_equal(ls.diagnostics["length"], length)
    np.testing.assert_array_equal(ls.diagnostics["terminated"], terminated)
    np.testing.assert_array_equal(ls.diagnostics["steps"], length)
    np.testing.assert_array_equal(ls.values, TRAP_REWARD * length)
    assert (ls.diagnostics["std"] == 0).all() and (ls.diagnostics["stderr"] == 0).all()  # one exact episode
    assert summarize(ls)["total_steps"] == length.sum()


def test_trajectory_values_are_those_of_a_plain_call(trap, trap_plane):
    ls = evaluate(trap, trap_plane, 1.0, 5, batch_size=4)
    points = trap_plane.points(ls.alpha, ls.beta)
    np.testing.assert_array_equal(ls.values.ravel(), trap(points))
    steps = trap.simulated_steps
    values, stats = trap.evaluate_with_diagnostics(points)
    np.testing.assert_array_equal(values, trap(points))
    assert trap.simulated_steps - steps == 2 * stats["steps"].sum()  # counted like any call, no extra rollout


# -- a policy landscape ----------------------------------------------------------------------------------------
def walk_expected(f, points: np.ndarray) -> dict[str, np.ndarray]:
    """Closed-form per-episode returns, lengths and endings of the walk, from the policy's action on each start."""
    starts = np.array([walk_start(f.seed + i) for i in range(f.n_episodes)], dtype=float)
    actions = f.predict(points, starts.reshape(-1, 1))[..., 0]  # (K, N): one action per episode
    step = np.where(actions > 0, 2, 1)
    full = np.ceil((GOAL - starts) / step)
    return {"starts": starts, "lengths": np.minimum(full, WALK_STEPS), "terminated": full <= WALK_STEPS,
            "returns": WALK_REWARD * np.minimum(full, WALK_STEPS)}


def test_the_landscape_of_a_policy_has_statistics_of_closed_form_and_numpy(walk):
    plane = random_plane(walk.center, seed=1)
    ls = evaluate(walk, plane, 2.0, 5, batch_size=6)
    exp = walk_expected(walk, plane.points(ls.alpha, ls.beta))
    assert len(set(exp["starts"])) > 1 and walk.effective_episodes == walk.n_episodes  # the N episodes differ
    assert 0 < exp["terminated"].mean() < 1
    shape = ls.values.shape
    np.testing.assert_array_equal(ls.values, exp["returns"].mean(axis=1).reshape(shape))
    np.testing.assert_array_equal(ls.diagnostics["length"], exp["lengths"].mean(axis=1).reshape(shape))
    np.testing.assert_array_equal(ls.diagnostics["terminated"], exp["terminated"].mean(axis=1).reshape(shape))
    np.testing.assert_array_equal(ls.diagnostics["steps"], exp["lengths"].sum(axis=1).reshape(shape))
    std = np.std(exp["returns"], axis=1, ddof=1).reshape(shape)
    np.testing.assert_allclose(ls.diagnostics["std"], std, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ls.diagnostics["stderr"], std / 2.0, rtol=1e-12, atol=1e-15)  # sqrt(4) episodes
    assert (ls.diagnostics["std"] > 0).any()


def test_policy_values_bit_for_bit_and_on_worker_processes(walk):
    plane = random_plane(walk.center, seed=2)
    here = evaluate(walk, plane, 1.0, 4, batch_size=5)
    np.testing.assert_array_equal(here.values.ravel(), walk(plane.points(here.alpha, here.beta)))
    there = evaluate(walk, plane, 1.0, 4, batch_size=5, backend="processes", workers=2)
    np.testing.assert_array_equal(there.values, here.values)
    assert there.diagnostics.keys() == here.diagnostics.keys()
    for name in POINT_STATISTICS:
        np.testing.assert_array_equal(there.diagnostics[name], here.diagnostics[name])


def test_an_exact_policy_episode_has_zero_spread_one_of_a_random_start_nan():
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.objectives.policy import SB3PolicyObjective

    torch.manual_seed(0)
    cases = [(make_trap, 3, 0.0), (make_trap, 1, 0.0), (make_walk, 1, np.nan)]
    for make, n, expected in cases:  # a fixed start under a deterministic policy: one episode stands for all
        model = PPO("MlpPolicy", make(), policy_kwargs={"net_arch": [4]}, n_steps=64, batch_size=64, device="cpu")
        f = SB3PolicyObjective(model, make, n_episodes=n, max_steps=5)
        X = f.center + np.random.default_rng(0).normal(size=(2, f.dim))
        assert f.effective_episodes == 1 and f.exact == (make is make_trap)
        _, stats = f.evaluate_with_diagnostics(X)
        np.testing.assert_array_equal(stats["stderr"], [expected, expected])
        np.testing.assert_array_equal(stats["std"], [expected, expected])
        f.close()


# -- chunks and files ------------------------------------------------------------------------------------------
def _same(a: Landscape, b: Landscape) -> None:
    np.testing.assert_array_equal(a.values, b.values)
    assert a.diagnostics.keys() == b.diagnostics.keys()
    for name in a.diagnostics:
        np.testing.assert_array_equal(a.diagnostics[name], b.diagnostics[name])


def test_a_resumed_landscape_keeps_its_diagnostics(trap, trap_plane, tmp_path, monkeypatch):
    full = evaluate(trap, trap_plane, 1.0, 7, batch_size=10, chunk_dir=tmp_path)
    chunk = np.load(tmp_path / "chunk-000000.npy")
    assert chunk.shape == (10, 1 + len(POINT_STATISTICS))  # the chunks on disk carry the statistics
    for suffix in ("npy", "json"):
        (tmp_path / f"chunk-000002.{suffix}").unlink()
    again = evaluate(trap, trap_plane, 1.0, 7, batch_size=10, chunk_dir=tmp_path)
    assert again.metadata["n_evaluated_now"] == 10
    _same(again, full)

    def refuse(*args, **kwargs):
        raise AssertionError("a finished landscape was evaluated again")

    monkeypatch.setattr(trap, "evaluate_with_diagnostics", refuse)
    loaded = evaluate(trap, trap_plane, 1.0, 7, batch_size=10, chunk_dir=tmp_path)
    assert loaded.metadata["n_evaluated_now"] == 0
    _same(loaded, full)


def test_stored_chunks_without_statistics_are_kept_with_nan_statistics(trap, trap_plane, tmp_path):
    full = evaluate(trap, trap_plane, 1.0, 5, batch_size=10, chunk_dir=tmp_path)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    with ChunkStore.open(tmp_path, manifest["fingerprint"], manifest["chunk_sizes"], columns=6) as store:
        store.write(0, full.values.ravel()[:10])  # a chunk of values alone, as stored before statistics
    with pytest.warns(UserWarning, match="1 chunk.*without per-point diagnostics"):
        again = evaluate(trap, trap_plane, 1.0, 5, batch_size=10, chunk_dir=tmp_path)
    assert again.metadata["n_evaluated_now"] == 0
    np.testing.assert_array_equal(again.values, full.values)
    length = again.diagnostics["length"].ravel()
    assert np.isnan(length[:10]).all()
    np.testing.assert_array_equal(length[10:], full.diagnostics["length"].ravel()[10:])


def test_objectives_without_statistics_store_plain_value_chunks(tmp_path):
    f = IllConditionedQuadratic(dim=3, k=1, eps=0.1)
    ls = evaluate(f, random_plane(f.center, seed=0), 1.0, 3, batch_size=4, chunk_dir=tmp_path)
    assert np.load(tmp_path / "chunk-000000.npy").shape == (4,)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = evaluate(f, random_plane(f.center, seed=0), 1.0, 3, batch_size=4, chunk_dir=tmp_path)
    np.testing.assert_array_equal(again.values, ls.values)
    assert again.diagnostics == {}


def test_save_load_round_trip_and_old_files(trap, trap_plane, tmp_path):
    ls = evaluate(trap, trap_plane, 1.0, 5, batch_size=25)
    path = ls.save(tmp_path / "trap")
    with np.load(path) as z:
        assert sorted(k for k in z.files if k.startswith("diagnostic_")) == sorted(
            f"diagnostic_{n}" for n in POINT_STATISTICS)
        old_arrays = {k: z[k] for k in ("values", "alpha", "beta", "center", "u", "v")}
    _same(load_landscape(path), ls)
    np.savez(tmp_path / "old.npz", **old_arrays)  # a file of before: the six arrays alone
    (tmp_path / "old.json").write_bytes((tmp_path / "trap.json").read_bytes())
    old = load_landscape(tmp_path / "old.npz")
    assert old.diagnostics == {}
    np.testing.assert_array_equal(old.values, ls.values)
    plain = Landscape(ls.values, ls.alpha, ls.beta, ls.plane)
    with np.load(plain.save(tmp_path / "plain")) as z:
        assert sorted(z.files) == sorted(old_arrays)  # a landscape without diagnostics: the file as before
    assert ls.blurred(1.0).diagnostics.keys() == ls.diagnostics.keys()
    with pytest.raises(ValueError, match="`diagnostics"):
        Landscape(ls.values, ls.alpha, ls.beta, ls.plane, diagnostics={"length": np.zeros(3)})


def test_grid_statistics_for_objectives_without_them():
    f = IllConditionedQuadratic(dim=2, k=1, eps=0.1)
    grid = GridStatistics(f, 4)
    assert grid.function is f and grid.columns == 1 and grid.chunk_shape(3) == (3,)
    assert grid.put(0, np.arange(4.0)).tolist() == [0.0, 1.0, 2.0, 3.0] and grid.finish((2, 2)) == {}


# -- the figure ------------------------------------------------------------------------------------------------
def test_diagnostics_figure(walk, tmp_path):
    from landscape_gym.plotting import diagnostics_figure, save_figure

    plane = random_plane(walk.center, seed=1)
    ls = evaluate(walk, plane, 2.0, 5, batch_size=25, metadata={"center": "policy"})
    fig = diagnostics_figure(ls, title="walk")
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(axes) == 4  # the slice and three panels
    limits = {(ax.get_xlim(), ax.get_ylim()) for ax in axes}
    assert limits == {((-2.0, 2.0), (-2.0, 2.0))}  # one plane, one extent
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert any("control steps" in t for t in labels) and any("fraction" in t for t in labels)
    assert any("return units" in t for t in labels)
    save_figure(fig, tmp_path / "walk.png")
    from PIL import Image

    with Image.open(tmp_path / "walk.png") as im:
        assert round(im.info["dpi"][0]) == 200
    with pytest.raises(ValueError, match="`panels`"):
        diagnostics_figure(ls, panels=("speed",))
    bare = Landscape(ls.values, ls.alpha, ls.beta, ls.plane)
    with pytest.raises(ValueError, match="`landscape`"):
        diagnostics_figure(bare)


def test_a_time_budget_keeps_the_diagnostics_of_the_points_it_evaluated(trap, trap_plane):
    from landscape_gym.grid.slicing import BudgetedObjective, take_slice

    full = evaluate(trap, trap_plane, 1.0, 5, batch_size=5)
    # the deadline has passed: only the row holding the center is evaluated, the other points are NaN
    budgeted = BudgetedObjective(trap, deadline=0.0, keep=trap_plane.center)
    assert budgeted.diagnostic_names == trap.diagnostic_names
    cut = evaluate(budgeted, trap_plane, 1.0, 5, batch_size=5)
    assert budgeted.cut == 20
    row = cut.center_index[0]
    for name in trap.diagnostic_names:
        np.testing.assert_array_equal(cut.diagnostics[name][row], full.diagnostics[name][row])
        assert np.isnan(np.delete(cut.diagnostics[name], row, axis=0)).all()
    sliced = take_slice(trap, trap_plane, extent=1.0, resolution=5, max_eval_seconds=1e-9).landscape
    assert set(sliced.diagnostics) == set(trap.diagnostic_names)
