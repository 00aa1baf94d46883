"""A drop-in Stable-Baselines3 callback that logs the optimization landscape around the policy as it trains.

Holds:

- :class:`LandscapeCallback`: every ``every_timesteps`` it snapshots the actor, evaluates a 2D slice of the
  mean episode return around it (:class:`~landscape_gym.objectives.policy.SB3PolicyObjective`, on its own
  evaluation env copies) along a plane drawn once per run, saves the model, the parameter vector, a
  ``snapshot.json`` and the :class:`~landscape_gym.grid.landscape.Landscape` side by side, and writes image and
  scalars to the run's TensorBoard (:class:`~landscape_gym.callbacks.tensorboard.LandscapeTensorBoardWriter`).

It is a thin adapter over the framework-free :class:`~landscape_gym.callbacks.logger.LandscapeLogger` (the same
settings, worker, cadence, faults, files and TensorBoard layout): it attaches the model's objective and its
TensorBoard run folder, and drives the logger's lifecycle from SB3's template methods. The callback reaches
training only through ``self.model`` and ``self.logger``:

1. ``__init__``: arguments are validated and the evaluation env is checked for determinism
   (:func:`landscape_gym.wrappers.require_determinism`), so bad input fails before training starts.
2. ``_init_callback`` (at ``learn()``, before the first step): the actor is inspected (a model without an actor
   or an eval env whose action space the actor cannot serve is refused here), the plane is drawn from the
   initial parameters, the TensorBoard run folder is found (SB3's own when the model logs to TensorBoard), and
   it (and ``save_dir`` when it lies elsewhere) is owned by this run until :meth:`LandscapeCallback.close`: a
   folder another live run owns is refused, or a sub-folder taken (``folder_in_use``).
3. ``_on_training_start``: the slices a checkpoint held in flight (:meth:`LandscapeCallback.load_state_dict`) are
   queued again, first and in order; with ``at_start=True`` (the default) the start slice is due, at the first
   ``learn()`` of a run. When ``every_timesteps`` gives no slice before the end of this ``learn()``
   (``total_timesteps``), one :class:`~landscape_gym.callbacks.faults.LandscapeWarning` says so, once per run.
4. ``_on_step``: with ``path=True`` the actor's parameters are kept every ``path_every`` timesteps. At every
   multiple of ``every_timesteps`` (crossed, with vectorized envs:
   :class:`landscape_gym.common.triggers.EveryN`) a slice is due; one due at or after ``total_timesteps`` is left to
   the end slice (step 5), which takes it after the last update. The training thread takes the snapshot (a copy of
   the actor's parameters and normalization statistics, ``snapshot_state()``), skips it if it equals the last
   one (``"duplicate"``), saves ``actor_parameters.npy``, ``snapshot.json`` and ``model.zip`` (which needs the
   model), and then either queues it for the background worker (``mode="async"``,
   :class:`~landscape_gym.callbacks.background.SliceWorker`: it evaluates, renders and writes, in FIFO order)
   or slices it right there (``mode="sync"``). It always returns True: the callback never stops training.
5. ``_on_training_end`` (SB3 calls it when ``learn()`` ends, also when a callback returned False): with
   ``at_end=True`` (the default) the end slice is due at the final ``num_timesteps``, unless a slice was already
   due at that step or the policy is the one of the last slice; it is never skipped for ``max_overhead`` or a
   full queue. Then the callback waits for the worker's queue (a progress bar on a terminal,
   ``finish_timeout``), closes it, slices the path (``path=True``), flushes its writer, gives its folders back and
   closes the evaluation envs. Calling ``learn()`` again
   (``reset_num_timesteps=False``) goes on with the same plane, cadence, colour scale and history.

Skipped, late and failed slices go to :class:`~landscape_gym.callbacks.faults.SliceFaults` (a warning once per
reason, ``landscape/skipped`` and ``landscape/errors`` in TensorBoard, the error as text). An exception in a
slice, or a worker that dies, never ends training unless ``on_error="raise"``.

Training is never changed (docs/callback.md says how; ``tests/callbacks/test_sb3_callback.py`` compares PPO and
SAC trained with and without the callback bit for bit).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import gymnasium as gym
from stable_baselines3.common.callbacks import BaseCallback

from landscape_gym.objectives.policy import SB3PolicyObjective

from .logger import LandscapeLogger
from .run_folder import find_run_folder

__all__ = ["LandscapeCallback"]

_LOOP_ONLY = ("writer", "total_timesteps", "output", "params", "obs_transform", "algorithm",
              "owner")
"""LandscapeLogger arguments that SB3 answers itself (its TensorBoard writer, ``learn()``'s total, the model's
actor and algorithm): refused by the callback."""


_SETTINGS = frozenset(inspect.signature(LandscapeLogger).parameters) - set(_LOOP_ONLY) - {"eval_env", "verbose"}
"""The settings the callback takes (and forwards to its logger)."""


class LandscapeCallback(BaseCallback):
    """Log a 2D slice of the return landscape around the current policy every ``every_timesteps``.

    Args:
        eval_env: an env id (made with ``env_kwargs``), an :class:`~landscape_gym.envs.factory.EnvFactory` or a
            factory of fresh envs, deterministic from a reset seed (checked here). Never the training env.
        verbose: 1 prints one line per slice and every skipped or failed one.
        **settings: the keyword arguments of :class:`~landscape_gym.callbacks.logger.LandscapeLogger`, with its
            defaults (``every_timesteps=50_000``, ``resolution=11``, ``extent=1.0``, ``mode="async"``, ...), except
            those SB3 answers: ``writer``, ``total_timesteps``, ``output``, ``params``, ``obs_transform`` and
            ``algorithm``. ``log_dir`` is the TensorBoard folder when the model has no TensorBoard logger
            (``tensorboard_log``); with one, the landscape goes into SB3's own run folder. ``save_model`` saves
            ``model.zip`` (and ``vecnormalize.pkl``) with every snapshot.

    The defaults take every slice, one at the start and one at the end of training among them, and keep the
    training thread's cost to the snapshot and the model file (docs/callback.md). The logger's attributes
    (``snapshots``, ``history``, ``faults``, ``skipped``, ``plane``, ``objective``, ``save_dir``, ...) read through
    the callback; the logger itself is :attr:`landscape`.

    Example:
        >>> import tempfile, torch
        >>> from stable_baselines3 import PPO
        >>> torch.set_num_threads(1)
        >>> with tempfile.TemporaryDirectory() as d:
        ...     model = PPO("MlpPolicy", "Pendulum-v1", n_steps=32, batch_size=32, n_epochs=1, seed=0,
        ...                 policy_kwargs=dict(net_arch=[8]), tensorboard_log=d, device="cpu")
        ...     cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20)
        ...     _ = model.learn(128, callback=cb)
        ...     [p.name for p in cb.snapshots], cb.skipped
        (['step-000000000', 'step-000000064', 'step-000000128'], 0)
    """

    def __init__(self, eval_env: str | Callable[[], gym.Env], *, verbose: int = 0, **settings: Any) -> None:
        super().__init__(verbose=verbose)
        refused = sorted(set(settings) & set(_LOOP_ONLY))
        if refused:
            raise ValueError(f"LandscapeCallback does not take {refused}: SB3 gives them (the model's TensorBoard "
                             f"writer, learn()'s total_timesteps, the model's actor and algorithm)")
        unknown = sorted(set(settings) - _SETTINGS)
        if unknown:
            raise TypeError(f"LandscapeCallback got unexpected keyword argument(s) {unknown}; allowed: "
                            f"{sorted(_SETTINGS)}")
        self.landscape = LandscapeLogger(eval_env, verbose=verbose, owner="LandscapeCallback", **settings)
        """The logger this callback drives (every setting, the slices, their results)."""
        self.landscape.stretch = "learn()"
        self._objective_of: Any = None  # the model the logger's objective reads

    def __getattr__(self, name: str) -> Any:
        # The logger's attributes read through the callback (cb.snapshots, cb.faults, ...); only called for names
        # the callback itself lacks.
        if name in ("landscape", "model") or name.startswith("__"):  # model: SB3's, set at learn()
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        landscape = self.__dict__.get("landscape")
        if landscape is None or not hasattr(landscape, name):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(landscape, name)

    def __setattr__(self, name: str, value: Any) -> None:
        # A setting set on the callback (cb.at_end = False) is the logger's, as it was the callback's own; every
        # other attribute (SB3's model, num_timesteps, locals, ...) is the callback's.
        landscape = self.__dict__.get("landscape")
        if landscape is not None and name in _SETTINGS and name in landscape.__dict__:
            setattr(landscape, name, value)
        else:
            super().__setattr__(name, value)

    # -- lifecycle -------------------------------------------------------------------------------------
    def _init_callback(self) -> None:
        core = self.landscape
        objective = core.objective
        if objective is None or self._objective_of is not self.model:  # one per model, across learn() calls
            objective = SB3PolicyObjective(
                self.model, core.make_env, n_episodes=core.n_episodes, max_steps=core.max_steps,
                deterministic=core.deterministic, seed=core.seed, check_determinism=False,
            )
        run_dir, sb3_writer = find_run_folder(self.logger, core.log_dir)
        # From the model's count (a callback new to a loaded model has num_timesteps 0 until the first step).
        core.attach(objective, run_dir=run_dir, summary_writer=sb3_writer, model=self.model,
                    step=int(self.model.num_timesteps))
        self._objective_of = self.model  # only once the logger holds this model's objective

    def _on_training_start(self) -> None:
        self.landscape.start(int(self.num_timesteps), total_timesteps=_learn_total(self.locals, self.model))

    def _on_step(self) -> bool:
        self.landscape.observe(int(self.num_timesteps))
        return True

    def _on_training_end(self) -> None:
        self.num_timesteps = int(self.model.num_timesteps)  # SB3 updates it only before _on_step
        self.landscape.end(self.num_timesteps)
        if self.landscape.objective is not None:
            self.landscape.objective.close()

    def close(self, timeout: float | None = None) -> None:
        """Wait for the worker's queue (up to ``timeout``, default ``finish_timeout``), close it and the writer,
        and write the run's animation (:meth:`LandscapeLogger.finish
        <landscape_gym.callbacks.logger.LandscapeLogger.finish>`)."""
        self.landscape.finish(timeout)

    # -- state of a resumed run ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """What a new callback resuming this run needs, as plain picklable data (:meth:`LandscapeLogger.state_dict
        <landscape_gym.callbacks.logger.LandscapeLogger.state_dict>`): the slices still in the worker are in it,
        so a checkpoint never waits for the worker."""
        return self.landscape.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Go on from :meth:`state_dict` (call it before ``learn()``)."""
        self.landscape.load_state_dict(state)


def _settings_signature() -> inspect.Signature:
    """``LandscapeCallback(eval_env, *, <the logger's settings>, verbose=0)`` for help() and IDEs."""
    logger = inspect.signature(LandscapeLogger).parameters
    kept = [p for name, p in logger.items() if name not in _LOOP_ONLY]
    return inspect.Signature([inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD), *kept],
                             return_annotation=None)


LandscapeCallback.__init__.__signature__ = _settings_signature()  # type: ignore[attr-defined]


def _learn_total(locals_: dict[str, Any] | None, model: Any) -> int | None:
    """The ``num_timesteps`` at which this ``learn()`` stops: its ``total_timesteps`` as SB3's ``_setup_learn``
    left it (the model's count added when ``reset_num_timesteps=False``); None when neither says."""
    total = (locals_ or {}).get("total_timesteps", getattr(model, "_total_timesteps", None))
    try:
        return None if total is None else int(total)
    except (TypeError, ValueError):
        return None
