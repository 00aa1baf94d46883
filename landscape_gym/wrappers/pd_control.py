"""Target-state actions: joint targets turned into torques by a PD controller (§5 of the paper).

* ``TargetStateActions`` - the action is a vector of target positions for the actuated joints of a MuJoCo env;
  the wrapper applies ``τ = clip(kp (q̄ - q) - kd q̇, ctrlrange)``.

How the torque reaches the physics. A Gymnasium ``MujocoEnv.step(action)`` calls
``self.do_simulation(action, self.frame_skip)`` and then computes its reward, using ``action`` for the control
cost (``reward_ctrl``). During each wrapped step this wrapper installs its own ``do_simulation`` on the
unwrapped env (an instance attribute, removed again in a ``finally``): it ignores the ``ctrl`` argument and
steps MuJoCo itself, setting ``data.ctrl`` from the PD law either once per control step
(``update="control_step"``: one ``mj_step(nstep=frame_skip)``, a zero-order hold) or before every physics
substep (``update="substep"``: ``frame_skip`` single ``mj_step`` calls, the PD loop running at the physics
rate), then calls ``mj_rnePostConstraint`` as Gymnasium does. Everything else of the env's ``step`` (position
differences over ``dt``, the reward, the termination, the observation) runs unchanged, which is why this is
preferred over stepping the physics from outside with a patched ``frame_skip``.

What the env's control cost means. The env computes ``reward_ctrl`` from the action it is given, which is set by
``env_action``:

- ``"torque"`` (default): the PD torque at the start of the control step. With ``update="control_step"`` that is
  exactly the torque applied for the whole step; with ``update="substep"`` it is the first substep's torque
  (later substeps' torques differ, as the state moves).
- ``"target"``: the target vector ``q̄`` itself (an effort cost on the targets, not on torques).

The torques actually applied are in ``info["pd_torque_substeps"]`` (shape ``(frame_skip, nu)``), their mean over
the step in ``info["pd_torque"]`` and the target in ``info["pd_target"]``; the ``"control"`` term of
:func:`~landscape_gym.wrappers.cost_terms.locomotion_cost_terms` uses the substep torques. Torques are in MuJoCo
control units (``data.ctrl``); a v5 motor actuator multiplies them by its ``gear`` to get the joint torque.

The paper's pendulum is not a MuJoCo env; it has this action space built in: ``action_mode="target_angle"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium.core import ObsType

from landscape_gym.common.validation import check_array, check_choice
from landscape_gym.wrappers._utils import mujoco_unwrapped, require_mujoco

__all__ = ["ENV_ACTIONS", "UPDATES", "TargetStateActions"]

UPDATES: tuple[str, ...] = ("substep", "control_step")
ENV_ACTIONS: tuple[str, ...] = ("torque", "target")


def _numbers(value: Any, name: str, nu: int) -> np.ndarray:
    """A number or one number per actuator as a float64 array (NaN and inf left to the caller)."""
    arr = check_array(value, name, finite=False)
    if np.asarray(value).dtype == bool or arr.ndim > 1 or arr.size not in (1, nu):  # True is no gain
        raise ValueError(f"`{name}` should be a number or one number per actuator ({nu}). Received {value}")
    return arr


def _gain(value: float | Sequence[float], name: str, nu: int) -> np.ndarray:
    arr = _numbers(value, name, nu)
    # A negative gain pushes the joint away from its target (kp) or pumps energy in (kd): unstable by design.
    if not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"`{name}` should be finite and >= 0. Received {value}")
    return np.broadcast_to(arr, (nu,)).copy()


def _actuated_joints(model: Any) -> list[int]:
    """The joint each actuator drives; every actuator must drive a hinge or slide joint (one position each)."""
    import mujoco

    joint_ids = []
    for a in range(int(model.nu)):
        jid = int(model.actuator_trnid[a, 0])
        if int(model.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT) or int(model.jnt_type[jid]) not in (
            int(mujoco.mjtJoint.mjJNT_HINGE),
            int(mujoco.mjtJoint.mjJNT_SLIDE),
        ):
            raise ValueError(
                f"Actuator {model.actuator(a).name!r} does not drive a hinge or slide joint; "
                "TargetStateActions needs one position per actuator"
            )
        joint_ids.append(jid)
    return joint_ids


def _target_bounds(model: Any, joint_ids: list[int], target_low: Any,
                   target_high: Any) -> tuple[np.ndarray, np.ndarray]:
    """The target action space's bounds: the given ones, else the joint ranges (±π for an unlimited hinge, ±∞ for
    an unlimited slide)."""
    import mujoco

    nu = len(joint_ids)
    low = np.empty(nu)
    high = np.empty(nu)
    for a, jid in enumerate(joint_ids):
        if model.jnt_limited[jid]:
            low[a], high[a] = model.jnt_range[jid]
        elif int(model.jnt_type[jid]) == int(mujoco.mjtJoint.mjJNT_HINGE):
            low[a], high[a] = -np.pi, np.pi
        else:
            low[a], high[a] = -np.inf, np.inf
    for name, given, default in (("target_low", target_low, low), ("target_high", target_high, high)):
        if given is not None:
            arr = _numbers(given, name, nu)
            if np.isnan(arr).any():
                raise ValueError(f"`{name}` should be a number or one number per actuator ({nu}). Received {given}")
            default[:] = np.broadcast_to(arr, (nu,))
    if not (low < high).all():
        raise ValueError(f"`target_low` should be < `target_high` for every actuator. Received low={low}, "
                         f"high={high}")
    return low, high


class TargetStateActions(gym.Wrapper[ObsType, np.ndarray, ObsType, np.ndarray], gym.utils.RecordConstructorArgs):
    """Actions are target joint positions ``q̄``; a PD controller turns them into clipped torques (§5).

    ``τ = clip(kp (q̄ - q) - kd q̇, ctrlrange)`` for each actuator, with ``q``, ``q̇`` the position and velocity of
    the hinge or slide joint that the actuator drives (read from the model: ``actuator_trnid``). The new action
    space is a ``Box`` of targets: each joint's ``range`` where it is limited, ``[-π, π]`` for an unlimited hinge,
    or ``target_low``/``target_high`` when given. See the module docstring for how the torque is applied
    (``update``) and what the env's control cost then means (``env_action``).

    Example:
        >>> import gymnasium as gym
        >>> env = TargetStateActions(gym.make("Hopper-v5"), kp=1.0, kd=0.05)
        >>> env.action_space.low.round(3), env.action_space.high.round(3)  # the joint ranges
        (array([-2.618, -2.618, -0.785], dtype=float32), array([0.   , 0.   , 0.785], dtype=float32))
        >>> _ = env.reset(seed=0)
        >>> target = np.array([-0.5, -0.5, 0.3])
        >>> for _ in range(20):
        ...     obs, reward, terminated, truncated, info = env.step(target)
        >>> np.round(env.unwrapped.data.qpos[3:6] - target, 2)  # started at about 0, i.e. 0.5 away
        array([-0.01, -0.01,  0.04])
        >>> info["pd_torque_substeps"].shape, bool(np.abs(info["pd_torque_substeps"]).max() <= 1.0)
        ((4, 3), True)

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(
        self,
        env: gym.Env[ObsType, np.ndarray],
        kp: float | Sequence[float] = 1.0,
        kd: float | Sequence[float] = 0.05,
        update: str = "substep",
        env_action: str = "torque",
        target_low: float | Sequence[float] | None = None,
        target_high: float | Sequence[float] | None = None,
    ) -> None:
        """Wrap ``env``.

        Args:
            env: a MuJoCo env whose actuators all drive hinge or slide joints.
            kp: proportional gain(s), control units per unit of position error (>= 0).
            kd: derivative gain(s), control units per unit of joint velocity (>= 0).
            update: ``"substep"`` (PD re-evaluated before every physics substep) or ``"control_step"`` (once per
                ``step``, held for ``frame_skip`` substeps).
            env_action: what the env's ``step`` receives as its action, and so what its control cost is
                computed on: ``"torque"`` (the PD torque at the start of the step) or ``"target"``.
            target_low: lower bound(s) of the target action space (default: joint ranges).
            target_high: upper bound(s) of the target action space (default: joint ranges).
        """
        unwrapped = require_mujoco(
            env,
            "TargetStateActions",
            hint="The paper's pendulum has target-angle actions built in: action_mode='target_angle'.",
        )
        update = check_choice(update, "update", UPDATES)
        env_action = check_choice(env_action, "env_action", ENV_ACTIONS)
        if "do_simulation" in vars(unwrapped):
            raise ValueError("The env's `do_simulation` is already replaced (is a TargetStateActions inside?)")
        model = unwrapped.model
        nu = int(model.nu)
        if nu == 0:
            raise ValueError("The MuJoCo model has no actuators")
        joint_ids = _actuated_joints(model)
        kp_arr, kd_arr = _gain(kp, "kp", nu), _gain(kd, "kd", nu)
        low, high = _target_bounds(model, joint_ids, target_low, target_high)
        gym.utils.RecordConstructorArgs.__init__(
            self, kp=kp, kd=kd, update=update, env_action=env_action, target_low=target_low, target_high=target_high
        )
        gym.Wrapper.__init__(self, env)
        self.kp, self.kd, self.update, self.env_action = kp_arr, kd_arr, update, env_action
        self.action_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self._qpos_adr = model.jnt_qposadr[joint_ids].astype(np.int64)
        self._dof_adr = model.jnt_dofadr[joint_ids].astype(np.int64)
        limited = model.actuator_ctrllimited.astype(bool)
        self.ctrl_low = np.where(limited, model.actuator_ctrlrange[:, 0], -np.inf)
        self.ctrl_high = np.where(limited, model.actuator_ctrlrange[:, 1], np.inf)
        self._target: np.ndarray = np.zeros(nu)
        self._torques: np.ndarray | None = None

    def pd_torque(self, target: np.ndarray) -> np.ndarray:
        """The clipped PD torque toward ``target`` from the env's current state."""
        data = mujoco_unwrapped(self.env).data
        q, qd = data.qpos[self._qpos_adr], data.qvel[self._dof_adr]
        return np.clip(self.kp * (target - q) - self.kd * qd, self.ctrl_low, self.ctrl_high)

    def _do_simulation(self, ctrl: Any, n_frames: int) -> None:
        import mujoco

        unwrapped = mujoco_unwrapped(self.env)
        model, data = unwrapped.model, unwrapped.data
        torques = np.empty((int(n_frames), model.nu))
        if self.update == "control_step":
            torques[:] = self.pd_torque(self._target)
            data.ctrl[:] = torques[0]
            mujoco.mj_step(model, data, nstep=int(n_frames))
        else:
            for k in range(int(n_frames)):
                torques[k] = self.pd_torque(self._target)
                data.ctrl[:] = torques[k]
                mujoco.mj_step(model, data)
        # As Gymnasium's MujocoEnv does: force-related quantities (cacc, cfrc_ext) for the reward and observation.
        mujoco.mj_rnePostConstraint(model, data)
        self._torques = torques

    def step(self, action: np.ndarray) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        target = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        unwrapped = mujoco_unwrapped(self.env)
        self._target = target
        self._torques = None
        env_action = self.pd_torque(target) if self.env_action == "torque" else target.copy()
        unwrapped.do_simulation = self._do_simulation
        try:
            obs, reward, terminated, truncated, info = self.env.step(env_action)
        finally:
            del unwrapped.do_simulation
        if self._torques is None:
            raise RuntimeError(f"{type(unwrapped).__name__}.step did not call do_simulation; cannot apply PD torques")
        info["pd_target"] = target
        info["pd_torque"] = self._torques.mean(axis=0)
        info["pd_torque_substeps"] = self._torques
        return obs, reward, terminated, truncated, info
