"""The contract of :class:`~landscape_gym.objectives.base.Objective`, run over every objective class of the package.

Every module of ``landscape_gym`` (``landscape_gym.callbacks`` included) is imported, every concrete subclass of
``Objective`` defined at the top level of one of them is collected, and each is built by the small factories of
:data:`FACTORIES` (keyed by class name, so a class that moves between modules keeps its factory). A class with
no factory fails :func:`test_every_objective_class_has_a_factory`: a new objective joins the contract by adding
one. For every factory:

- ``objective(X)`` is a float64 array of shape ``(K,)`` for ``K = 1`` and ``K = 5``; ``sense`` is "min" or "max";
- a batch gives the values of its points evaluated one by one (exactly; see ``Case.rtol`` for the exception);
- ``metadata()`` is plain JSON (``json.loads(json.dumps(m)) == m``) and describes the objective, not its use:
  it is the same before and after an evaluation (a counter such as ``simulated_steps`` does not belong there);
- a pickled copy gives the same values on the same ``X`` and the same metadata;
- a wrong shape or a non-finite entry of ``X`` raises ``ValueError`` naming ``X``.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import json
import pickle
import pkgutil
import sys
import textwrap
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

import landscape_gym
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.synthetic import Bimodal, IllConditionedQuadratic, Rastrigin
from landscape_gym.objectives.trajectory import TrajectoryObjective

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"


# -- discovery -------------------------------------------------------------------------------------------------
def _import_everything() -> tuple[list[str], dict[str, str]]:
    """Import every module of the package; returns the imported names and ``{name: error}`` of the others."""
    errors: dict[str, str] = {}
    names: list[str] = []

    def onerror(name: str) -> None:
        errors[name] = repr(sys.exc_info()[1])

    roots = [("landscape_gym", landscape_gym.__path__)]
    try:
        import landscape_gym.callbacks as callbacks

        roots.append(("landscape_gym.callbacks", callbacks.__path__))
    except Exception as e:  # reported by test_every_module_imports
        errors["landscape_gym.callbacks"] = repr(e)
    for prefix, path in roots:
        for info in pkgutil.walk_packages(path, prefix + ".", onerror=onerror):
            try:
                importlib.import_module(info.name)
                names.append(info.name)
            except Exception as e:
                errors[info.name] = repr(e)
    return names, errors


def _stub(fn: Callable) -> bool:
    """Whether ``fn``'s body (after its docstring) is only ``raise NotImplementedError``."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    except (OSError, TypeError, SyntaxError):
        return False
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.FunctionDef) else []
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    if len(body) != 1 or not isinstance(body[0], ast.Raise) or body[0].exc is None:
        return False
    exc = body[0].exc.func if isinstance(body[0].exc, ast.Call) else body[0].exc
    return isinstance(exc, ast.Name) and exc.id == "NotImplementedError"


# Evaluation hooks: a class that inherits one of them as a `raise NotImplementedError` stub is a base class.
_HOOKS = ("_evaluate", "torch_forward", "__call__", "_rollouts")  # _rollouts: EpisodeObjective's own hook
# Base classes whose abstractness the hooks do not show (none yet).
ABSTRACT: frozenset[str] = frozenset()


def _is_abstract(cls: type) -> bool:
    if inspect.isabstract(cls) or cls.__name__ in ABSTRACT:
        return True
    return any(_stub(getattr(cls, hook)) for hook in _HOOKS if callable(getattr(cls, hook, None)))


def _defined_at_top_level(cls: type) -> bool:
    """A class its module exposes under its own name (not one made inside a function or a doctest)."""
    module = sys.modules.get(cls.__module__)
    return module is not None and getattr(module, cls.__qualname__, None) is cls


def objective_classes() -> list[type]:
    """Concrete subclasses of ``Objective`` (recursively) defined at the top level of a package module."""
    found: dict[type, None] = {}
    todo = list(Objective.__subclasses__())
    while todo:
        cls = todo.pop()
        todo.extend(cls.__subclasses__())
        if cls.__module__.startswith("landscape_gym.") and _defined_at_top_level(cls) and not _is_abstract(cls):
            found[cls] = None
    return sorted(found, key=lambda c: (c.__name__, c.__module__))


IMPORTED, IMPORT_ERRORS = _import_everything()
CLASSES = objective_classes()


# -- the factories ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One small instance of an objective class."""

    id: str
    build: Callable[[type], Objective]
    """Builds the instance from the class (the class is passed in, so it may live in any module)."""
    rtol: float = 0.0
    """Allowed relative difference between batched and one-by-one values (0: bit for bit)."""


# Torch float64 paths whose batch enters a matrix product (the spline expansion `X @ M.T`): the BLAS kernel, and
# so the summation order, can depend on the batch size. Measured on x86-64 with torch's bundled BLAS: K = 100
# points of the spline pendulum differ from one-by-one by 1.2e-16 relative, K <= 33 are bit for bit, and every
# other factory is bit for bit up to K = 100 (elementwise torch, MuJoCo, or one `bmm` matrix per actor).
TORCH_MATMUL_RTOL = 1e-12


def _ppo(env_id: str) -> object:
    import torch
    from stable_baselines3 import PPO

    torch.manual_seed(0)
    return PPO("MlpPolicy", env_id, policy_kwargs={"net_arch": [4]}, n_steps=64, batch_size=64, device="cpu", seed=0)


FACTORIES: dict[str, list[Case]] = {
    "IllConditionedQuadratic": [Case("quadratic", lambda cls: cls(dim=4, k=1, eps=0.01))],
    "Rastrigin": [Case("rastrigin", lambda cls: cls(dim=3))],
    "Bimodal": [Case("bimodal", lambda cls: cls(dim=3))],
    "PendulumTrajectory": [
        Case("torque-cost", lambda cls: cls(horizon=8)),
        Case("target-spline-reward", lambda cls: cls(horizon=8, n_knots=3, action_mode="target_angle",
                                                      reward_mode="reward", termination=2.0, alive_bonus=1.0),
             rtol=TORCH_MATMUL_RTOL),
    ],
    "PendulumPolicy": [Case("p-controller", lambda cls: cls(horizon=20, initial_angles=[0.3, -0.5]))],
    "TrajectoryObjective": [
        Case("halfcheetah-mujoco", lambda cls: cls("HalfCheetah-v5", horizon_steps=3, threads=1)),
        Case("pendulum-generic", lambda cls: cls(PENDULUM_ID, horizon_steps=5)),  # not MuJoCo: the generic engine,
    ],
    # A float32 network, but each of the K actors is its own matrix in `bmm`: bit for bit per point.
    "SB3PolicyObjective": [Case("ppo-pendulum", lambda cls: cls(_ppo(PENDULUM_ID), PENDULUM_ID, max_steps=10))],
    "TorchPolicyObjective": [Case("linear-pendulum", lambda cls: cls(__import__("torch").nn.Linear(2, 1), PENDULUM_ID,
                                                                   output="action", max_steps=10))],
    "ObjectiveWrapper": [Case("plain", lambda cls: cls(Rastrigin(dim=3))),
                         Case("episodes", lambda cls: cls(TrajectoryObjective(PENDULUM_ID, horizon_steps=5)))],
    "BudgetedObjective": [
        Case("no-deadline", lambda cls: cls(IllConditionedQuadratic(dim=3, k=1, eps=0.1), deadline=None)),
        Case("future-deadline", lambda cls: cls(Bimodal(dim=2), deadline=float("inf"))),
    ],
}

CASES = [pytest.param(cls, case, id=f"{cls.__name__}-{case.id}-{cls.__module__}")
         for cls in CLASSES for case in FACTORIES.get(cls.__name__, [])]

_BUILT: dict[tuple[type, str], Objective] = {}


def _objective(cls: type, case: Case) -> Objective:
    key = (cls, case.id)
    if key not in _BUILT:
        obj = case.build(cls)
        assert type(obj) is cls, f"the factory {case.id!r} of {cls.__name__} built a {type(obj).__name__}"
        _BUILT[key] = obj
    return _BUILT[key]


@pytest.fixture(scope="module", autouse=True)
def _close_objectives():
    yield
    for obj in _BUILT.values():
        close = getattr(obj, "close", None)
        if callable(close):
            close()
    _BUILT.clear()


def _points(obj: Objective, case: Case, k: int = 5) -> np.ndarray:
    rng = np.random.default_rng(zlib.crc32(case.id.encode()))
    return obj.center + 0.3 * rng.standard_normal((k, obj.dim))


def _assert_same(a: np.ndarray, b: np.ndarray, rtol: float) -> None:
    if rtol == 0.0:
        np.testing.assert_array_equal(a, b)
    else:
        np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol)


# -- the registry ----------------------------------------------------------------------------------------------
def test_every_module_imports():
    assert not IMPORT_ERRORS, "modules that do not import:\n" + "\n".join(f"{k}: {v}" for k, v in IMPORT_ERRORS.items())
    assert any(n.startswith("landscape_gym.callbacks.") for n in IMPORTED), "landscape_gym.callbacks was not walked"


def test_every_objective_class_has_a_factory():
    missing = [f"{c.__module__}.{c.__qualname__}" for c in CLASSES if not FACTORIES.get(c.__name__)]
    assert not missing, (f"objective classes without a factory: {missing}; add a small one to FACTORIES in "
                         "tests/test_objective_contract.py (every objective joins the contract)")
    stale = sorted(set(FACTORIES) - {c.__name__ for c in CLASSES})
    assert not stale, f"FACTORIES names classes that are not concrete objectives of the package: {stale}"


def test_discovery_finds_the_known_classes():
    names = {c.__name__ for c in CLASSES}
    assert {"IllConditionedQuadratic", "Rastrigin", "Bimodal", "PendulumTrajectory", "PendulumPolicy",
            "TrajectoryObjective", "SB3PolicyObjective", "BudgetedObjective"} <= names
    assert not names & {"TorchObjective", "Objective", "EpisodeObjective"}  # base classes: stubs for the hooks


# -- the contract ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("cls", "case"), CASES)
def test_attributes_and_shapes(cls, case):
    f = _objective(cls, case)
    assert f.sense in ("min", "max")
    assert isinstance(f.dim, int) and f.dim >= 1
    assert f.center.dtype == np.float64 and f.center.shape == (f.dim,)
    assert isinstance(f.name, str) and f.name and isinstance(f.label, str) and f.label
    X = _points(f, case)
    for k in (1, 5):
        values = f(X[:k])
        assert isinstance(values, np.ndarray) and values.dtype == np.float64 and values.shape == (k,)
        assert np.all(np.isfinite(values))


@pytest.mark.parametrize(("cls", "case"), CASES)
def test_a_batch_equals_its_points_one_by_one(cls, case):
    f = _objective(cls, case)
    X = _points(f, case)
    one_by_one = np.concatenate([f(X[i:i + 1]) for i in range(X.shape[0])])
    _assert_same(f(X), one_by_one, case.rtol)


@pytest.mark.parametrize(("cls", "case"), CASES)
def test_metadata_is_plain_json(cls, case):
    meta = _objective(cls, case).metadata()
    assert isinstance(meta, dict)
    assert json.loads(json.dumps(meta)) == meta
    f = _objective(cls, case)
    assert {k: meta.get(k) for k in ("name", "dim", "sense", "label")} == {
        "name": f.name, "dim": f.dim, "sense": f.sense, "label": f.label}


@pytest.mark.parametrize(("cls", "case"), CASES)
def test_metadata_does_not_change_while_it_runs(cls, case):
    f = _objective(cls, case)
    before = json.dumps(f.metadata(), sort_keys=True)
    f(_points(f, case, k=2))
    assert json.dumps(f.metadata(), sort_keys=True) == before


@pytest.mark.parametrize(("cls", "case"), CASES)
def test_a_pickled_copy_gives_the_same_values(cls, case):
    f = _objective(cls, case)
    X = _points(f, case)
    copy = pickle.loads(pickle.dumps(f))
    _assert_same(copy(X), f(X), case.rtol)
    assert copy.metadata() == f.metadata()
    close = getattr(copy, "close", None)
    if callable(close):
        close()


@pytest.mark.parametrize(("cls", "case"), CASES)
def test_bad_points_raise_a_value_error_naming_x(cls, case):
    f = _objective(cls, case)
    good = _points(f, case, k=2)
    nan, inf = good.copy(), good.copy()
    nan[1, 0] = np.nan
    inf[0, -1] = np.inf
    for bad in (good[:, :-1] if f.dim > 1 else np.zeros((2, 2)), np.zeros((2, f.dim + 1)), good[0], good[None],
                nan, inf):
        with pytest.raises(ValueError, match="`X`"):
            f(bad)
