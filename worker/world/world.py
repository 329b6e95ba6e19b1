"""The arm world: execute a complex policy, get one outcome record per primitive.

``World`` is a deterministic function of the policy (the world resets before every policy): it
holds its configuration and, built on first use, the constants precomputed from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from worker.world.config import WorldConfig
from worker.world.contacts import Contacts, ContactTrace
from worker.world.kinematics import Kinematics, tip_positions
from worker.world.policy import as_policy
from worker.world.records import CLEAN, OUT_OF_RANGE, pack_constants, records
from worker.world.spaces import SPACES, OutcomeSpace, outcome_spaces

# The float64 dtype numpy gives its float arrays (one object): a policy of any other dtype, an
# equal one included (another byte order, metadata), is converted by ``as_policy``.
_FLOAT64 = np.dtype(np.float64)

# The width of each space and where it starts among the outcome columns.
_SPACE_DIM = np.array([s.dim for s in SPACES])
_SPACE_START = np.array([s.offset for s in SPACES])


@dataclass(frozen=True)
class Trajectory:
    """Every step of one execution, for drawing it (``S = n * T``)."""

    angles: np.ndarray  # (S, J)
    tip: np.ndarray  # (S, 3)
    contacts: ContactTrace
    character: np.ndarray  # (S, 2): the character, refreshed at the end of each primitive
    steps_per_primitive: int

    def to_dict(self) -> dict[str, object]:
        """Plain lists for JSON (the dashboard's arm animation reads this)."""
        c = self.contacts
        return {
            "steps_per_primitive": self.steps_per_primitive,
            "angles": self.angles.tolist(),
            "tip": self.tip.tolist(),
            "hand": c.hand.tolist(),
            "pen": c.pen.tolist(),
            "pen_functional": c.pen_functional.tolist(),
            "drawing": c.drawing.tolist(),
            "line": [None if np.isnan(r[0]) else r.tolist() for r in c.line],
            "joystick1": c.handles[0].tolist(),
            "joystick2": c.handles[1].tolist(),
            "character": self.character.tolist(),
        }


@dataclass(frozen=True, init=False)
class Execution:
    """The ``n`` outcome records of a policy of ``n`` primitives.

    ``outcomes[k]`` packs the six spaces side by side (``SPACES[i].slice``), NaN where
    ``reached[k, i]`` is False. Record ``k`` is what the first ``k + 1`` primitives alone give.
    """

    outcomes: np.ndarray  # (n, TOTAL_DIM)
    reached: np.ndarray  # (n, N_SPACES) bool
    trajectory: Trajectory | None = None

    def __init__(
        self, outcomes: np.ndarray, reached: np.ndarray, trajectory: Trajectory | None = None
    ) -> None:
        # Written into the instance's dict directly: the generated __init__ of a frozen
        # dataclass sets each field through object.__setattr__, and every iteration executes.
        d = self.__dict__
        d["outcomes"] = outcomes
        d["reached"] = reached
        d["trajectory"] = trajectory


class World:
    """The simulated 3-joint arm with a pen, a floor, two joysticks and a video-game character."""

    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = config if config is not None else WorldConfig()

    @cached_property
    def spaces(self) -> tuple[OutcomeSpace, ...]:
        return outcome_spaces(self.config)

    @cached_property
    def reset_tip(self) -> np.ndarray:
        c = self.config
        xy = tip_positions(np.asarray(c.reset_angles, dtype=float), c.link_length)
        return np.array([xy[0], xy[1], max(c.reset_height, c.floor)])

    @cached_property
    def _kinematics(self) -> Kinematics:
        return Kinematics(self.config)

    @cached_property
    def _contacts(self) -> Contacts:
        return Contacts(self.config, self.reset_tip)

    @cached_property
    def _primitive_size(self) -> int:
        return self.config.primitive_size

    @cached_property
    def _records_args(self) -> tuple[np.ndarray, int, int, int]:
        """``records``' arguments after the policy (the configuration's, made once)."""
        c = self.config
        table = pack_constants(self._kinematics.kernel_args, self._contacts.kernel_args)
        return (table, c.steps, c.n_basis, c.n_joints)

    def execute(self, policy: object, trajectory: bool = False) -> Execution:
        """Execute a complex policy (``n x 13`` or flat ``13 n``, values in ``[-1, 1]``).

        Raises ``ValueError`` naming the problem for a malformed policy.
        """
        cfg = self.config
        if not trajectory:
            # A learner's policy is already a float (n, P) array: the kernel checks its values
            # (as_policy's test), and as_policy names the problem of any other.
            if not (
                type(policy) is np.ndarray
                and policy.dtype is _FLOAT64  # identity: a third of the cost of ==
                and policy.ndim == 2
                and policy.shape[0]
                and policy.shape[1] == self._primitive_size
            ):
                policy = as_policy(policy, cfg)
            if not policy.flags.c_contiguous:
                policy = np.ascontiguousarray(policy)
            table, steps, n_basis, n_joints = self._records_args
            outcomes, reached, status = records(policy, table, steps, n_basis, n_joints)
            if status != CLEAN:
                if status == OUT_OF_RANGE:
                    as_policy(policy, cfg)  # raises, naming the value
                outcomes, reached = only_finite_reached(outcomes, reached)
            return Execution(outcomes, reached)
        pol = as_policy(policy, cfg)
        n, T = pol.shape[0], cfg.steps
        tips, angles = self._kinematics.tips(pol)
        z_cmd = pol[:, -1]
        trace = self._contacts.simulate(
            tips, np.maximum(0.0, cfg.floor - z_cmd), z_cmd <= cfg.floor
        )
        step_char = np.repeat(np.vstack(([[0.0, 0.0]], trace.character[:-1])), T, axis=0)
        step_char[T - 1 :: T] = trace.character
        flat_angles = angles.transpose(0, 2, 1).reshape(n * T, -1)
        traj = Trajectory(flat_angles, tips, trace, step_char, T)
        outcomes, reached = only_finite_reached(trace.outcomes, trace.reached)
        return Execution(outcomes, reached, traj)


def only_finite_reached(outcomes: np.ndarray, reached: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A space whose outcome is not finite was not reached: NaN and ``reached`` False.

    Settings validation keeps the DMP stable (``WorldConfig``), so this holds by construction;
    the check makes it hold whatever the configuration (an unstable DMP's outcomes overflow),
    since a non-finite outcome marked reached poisons the memory, the interest model and the
    evaluation. One comparison in the common case: the count of finite numbers equals the width
    of the spaces reached.
    """
    finite = np.isfinite(outcomes)
    if np.count_nonzero(finite) == np.count_nonzero(np.repeat(reached, _SPACE_DIM, axis=1)):
        return outcomes, reached
    good = reached & np.logical_and.reduceat(finite, _SPACE_START, axis=1)
    return np.where(np.repeat(good, _SPACE_DIM, axis=1), outcomes, np.nan), good


def warm() -> None:
    """Compile (or load from numba's cache) the world's kernels, as an execution calls them: for
    a policy array of its own and for a read-only one (a chained procedure's, which numba
    types apart)."""
    policy = np.random.default_rng(0).uniform(-1, 1, (3, 13))
    World().execute(policy)
    policy.flags.writeable = False
    World().execute(policy)
