"""The pusher world's engine: Gymnasium's Pusher model (``assets/pusher_v5.xml``) in MuJoCo.

Workers only (the declaration's ``implementation``): the server never imports this module nor
``mujoco`` (docs/plugins.md, "Two halves"). A primitive is seven joint targets; over
``steps_per_primitive`` physics steps the joints' reference moves from where the primitive found
them to the targets along a minimum-jerk profile and holds them, tracked by a PD law that MuJoCo
computes in the model's own torque motors, bounded at +-2 N m as in Gymnasium (README, "Physics
settings"). The state (angles, velocities, the object) carries over from one primitive to the
next; every execution starts from the model's reset with the object at its fixed start.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from importlib.resources import files

import mujoco
import numpy as np

from impb_pusher.settings import PusherSettings
from impb_pusher.spaces import DRIVEN, JOINTS, MAX_SIZE, spaces

__all__ = ["MODEL_FILE", "Execution", "Pusher", "Trajectory", "minimum_jerk"]

MODEL_FILE = "assets/pusher_v5.xml"
TORQUE_BOUND = 2.0  # the Pusher's motors' ctrlrange, kept as the PD law's force bound
OBJECT_BODY_XY = (0.45, -0.05)  # the object body's position in the model: its slides' origin
_DRIVEN_COLUMNS = [JOINTS.index(j) for j, _, _ in DRIVEN]
RISE = 0.8  # the share of a primitive over which the reference moves; it holds the rest


@dataclass(frozen=True)
class Trajectory:
    """Every physics step of one execution (``S = n * steps_per_primitive``), for drawing it."""

    fingertip: np.ndarray  # (S, 3)
    object: np.ndarray  # (S, 2)
    steps_per_primitive: int


@dataclass(frozen=True)
class Execution:
    """One outcome record per primitive: ``outcomes`` packs the spaces side by side, NaN where
    ``reached`` is False; record ``k`` is what the first ``k + 1`` primitives alone give."""

    outcomes: np.ndarray  # (n, 7)
    reached: np.ndarray  # (n, 3) bool
    trajectory: Trajectory | None = None


def minimum_jerk(steps: int) -> np.ndarray:
    """The reference's progress at the end of each step: 0 to 1 over the first ``RISE`` share
    of the primitive (``10 s^3 - 15 s^4 + 6 s^5``, smooth in position, velocity and
    acceleration), then 1."""
    rise = max(1, round(RISE * steps))
    s = np.minimum(np.arange(1, steps + 1) / rise, 1.0)
    out: np.ndarray = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
    return out


class Pusher:
    """The 7-joint Pusher arm and its object on a table, driven by sequences of primitives."""

    def __init__(self, settings: PusherSettings | None = None) -> None:
        self.config = settings if settings is not None else PusherSettings()
        self.spaces = spaces()

    @cached_property
    def model(self) -> mujoco.MjModel:
        """The vendored model, its motors made PD servos of this run's gains, its object of this
        run's mass (README, "Physics settings")."""
        xml = files("impb_pusher").joinpath(MODEL_FILE).read_text()
        m = mujoco.MjModel.from_xml_string(xml)
        c = self.config
        m.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_gainprm[:, :] = 0.0
        m.actuator_biasprm[:, :] = 0.0
        m.actuator_gainprm[:, 0] = c.kp
        m.actuator_biasprm[:, 1] = -c.kp
        m.actuator_biasprm[:, 2] = -c.kd
        m.actuator_ctrlrange[:, :] = self.joint_range
        m.actuator_forcelimited[:] = 1
        m.actuator_forcerange[:, 0] = -TORQUE_BOUND
        m.actuator_forcerange[:, 1] = TORQUE_BOUND
        obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        m.body_mass[obj] = c.object_mass
        # The constants derived from masses (the constraints' regularisation among them).
        mujoco.mj_setConst(m, mujoco.MjData(m))
        return m

    @cached_property
    def _ids(self) -> dict[str, np.ndarray]:
        xml = files("impb_pusher").joinpath(MODEL_FILE).read_text()
        m = mujoco.MjModel.from_xml_string(xml)
        joint = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"r_{j}_joint") for j in JOINTS]
        slides = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("obj_slidex", "obj_slidey")
        ]
        return {
            "arm_qpos": m.jnt_qposadr[joint].copy(),
            "range": m.jnt_range[joint].copy(),
            "object_qpos": m.jnt_qposadr[slides].copy(),
            "tip": np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tips_arm")]),
        }

    @property
    def joint_range(self) -> np.ndarray:
        """(7, 2): each joint's range in radians, the span a primitive's parameter maps onto."""
        return self._ids["range"]

    @cached_property
    def _profile(self) -> np.ndarray:
        return minimum_jerk(self.config.steps_per_primitive)

    @property
    def start(self) -> np.ndarray:
        return np.array([self.config.object_x, self.config.object_y])

    def targets(self, policy: np.ndarray) -> np.ndarray:
        """(n, 7) joint targets (radians): each driven joint's parameter in [-1, 1] mapped onto
        its span (``DRIVEN``), the roll joints' 0."""
        lo = np.array([s[1] for s in DRIVEN])
        hi = np.array([s[2] for s in DRIVEN])
        out = np.zeros((len(policy), len(JOINTS)))
        out[:, _DRIVEN_COLUMNS] = lo + (np.clip(policy, -1.0, 1.0) + 1.0) * 0.5 * (hi - lo)
        return out

    def execute(self, policy: np.ndarray, trajectory: bool = False) -> Execution:
        policy = np.asarray(policy, dtype=float)
        if policy.ndim != 2 or policy.shape[1] != len(DRIVEN) or not 1 <= len(policy) <= MAX_SIZE:
            raise ValueError(
                f"policy: expected (1..{MAX_SIZE}, {len(DRIVEN)}) primitives, got {policy.shape}"
            )
        m = self.model
        d = mujoco.MjData(m)
        ids = self._ids
        arm, obj, tip = ids["arm_qpos"], ids["object_qpos"], int(ids["tip"][0])
        origin = np.asarray(OBJECT_BODY_XY)
        d.qpos[obj] = self.start - origin
        mujoco.mj_forward(m, d)
        steps = self.config.steps_per_primitive
        profile = self._profile[:, None]
        n = len(policy)
        outcomes = np.full((n, 7), np.nan)
        reached = np.zeros((n, 3), dtype=bool)
        tips = np.empty((n * steps, 3)) if trajectory else None
        objects = np.empty((n * steps, 2)) if trajectory else None
        goal = self.targets(policy)
        moved = self.config.moved
        for k in range(n):
            q0 = d.qpos[arm].copy()
            before = d.qpos[obj] + origin
            reference = q0 + (goal[k] - q0) * profile
            for t in range(steps):
                d.ctrl[:] = reference[t]
                mujoco.mj_step(m, d)
                if tips is not None and objects is not None:
                    mujoco.mj_kinematics(m, d)
                    tips[k * steps + t] = d.xpos[tip]
                    objects[k * steps + t] = d.qpos[obj] + origin
            mujoco.mj_kinematics(m, d)
            where = d.qpos[obj] + origin
            outcomes[k, 0:3] = d.xpos[tip]
            reached[k, 0] = True
            if np.linalg.norm(where - self.start) > moved:
                outcomes[k, 3:5] = where
                reached[k, 1] = True
            if np.linalg.norm(where - before) > moved:
                outcomes[k, 5:7] = where - before
                reached[k, 2] = True
        path = None
        if tips is not None and objects is not None:
            path = Trajectory(tips, objects, steps)
        return Execution(outcomes, reached, path)
