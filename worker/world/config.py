"""The world's configuration: every constant of docs/model.md, "The world", a validated field.

A run records the configuration it used, so the world is rebuilt exactly from it; nothing in the
world reads a constant from anywhere else.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, Field, model_validator

from worker.settings_types import FINITE, Integer, Real

Vec3 = tuple[Real, Real, Real]

LARGE = 1e6
"""The upper bound of the lengths, gains and scales: far beyond any meaningful arm, and where
the world's arithmetic (squares of distances, gains times errors) stays far from overflowing.
Without it, a finite but huge value (``grab_radius = 1e300``) overflowed in the world."""


class WorldConfig(BaseModel):
    """The arm world (docs/model.md, "The world"); the defaults' sources: "Defaults at a glance"."""

    model_config = FINITE

    # The arm (paper: 3 joints, links of 0.33).
    link_length: Real = Field(0.33, gt=0, le=LARGE)
    n_joints: Integer = Field(3, ge=1, le=12)
    reset_angles: tuple[Real, ...] = (0.0, 0.0, 0.0)
    reset_height: Real = 0.0
    floor: Real = Field(-0.2, description="z of the floor (paper: motions limited to z > -0.2)")

    # The DMP (Pastor et al. 2009 form).
    K: Real = Field(100.0, gt=0, le=LARGE)
    D: Real = Field(20.0, ge=0)
    alpha: Real = Field(4.0, gt=0, le=LARGE)
    tau: Real = Field(1.0, gt=0, le=LARGE)
    dt: Real = Field(0.02, gt=0)
    steps: Integer = Field(50, ge=1, le=10_000, description="time steps of one primitive")
    n_basis: Integer = Field(3, ge=2, le=50, description="forcing-term basis functions per joint")
    weight_scale: Real = Field(math.pi, gt=0, le=LARGE)
    goal_scale: Real = Field(math.pi, gt=0, le=LARGE)

    # Objects.
    pen_rest: Vec3 = (0.0, 0.6, 0.0)
    joystick1_centre: Vec3 = (-0.6, -0.3, 0.2)
    joystick2_centre: Vec3 = (0.6, -0.3, 0.2)
    joystick_half_side: Real = Field(0.2, gt=0, le=LARGE)
    grab_radius: Real = Field(0.15, gt=0, le=LARGE)
    break_press: Real = Field(
        0.2, ge=0, le=LARGE, description="the pen breaks when press exceeds this"
    )

    @model_validator(mode="after")
    def _fits_workspace(self) -> WorldConfig:
        if self.floor >= 1.0 or self.floor < -1.0:
            raise ValueError("floor must lie in [-1, 1)")
        if len(self.reset_angles) != self.n_joints:
            raise ValueError("reset_angles must have one angle per joint (n_joints)")
        if self.reset_height < self.floor:
            raise ValueError("reset_height must not be below the floor")
        return self

    @model_validator(mode="after")
    def _dmp_is_stable(self) -> WorldConfig:
        """Refuse a DMP whose semi-implicit Euler step diverges (non-finite outcomes).

        Without the forcing term, ``e = q - g`` and ``v`` step as ``v' = (1 - a) v - (dt K/tau)
        e`` then ``e' = e + (dt/tau) v'``: a linear map of trace ``2 - a - b`` and determinant
        ``1 - a``, with ``a = dt D/tau`` and ``b = dt^2 K/tau^2``. Its eigenvalues lie inside the
        unit circle (Jury: ``|det| < 1`` and ``|trace| < 1 + det``) exactly when ``0 < a < 2``
        and ``2a + b < 4`` (``b > 0`` holds since K > 0). The forcing term is bounded by the
        phase ``s``, which decays only when ``c = dt alpha/tau`` lies in (0, 2). Checked either
        side of each bound in ``tests/worker/world/test_dmp_stability.py``.
        """
        r = self.dt / self.tau  # products, not powers: an overflow gives inf (refused), not
        a = r * self.D  # an OverflowError
        b = r * r * self.K
        c = r * self.alpha
        if not (0 < a < 2 and 2 * a + b < 4):
            raise ValueError(
                "dt, D, K, tau: the DMP's Euler step diverges unless 0 < a < 2 and 2a + b < 4, "
                f"with a = dt*D/tau = {a:.6g} and b = dt**2*K/tau**2 = {b:.6g} "
                f"(2a + b = {2 * a + b:.6g}); use a smaller dt or a larger tau"
            )
        if not c < 2:
            raise ValueError(
                "dt, alpha, tau: the DMP's phase diverges unless dt*alpha/tau < 2, "
                f"not {c:.6g}; use a smaller dt or a larger tau"
            )
        return self

    @property
    def primitive_size(self) -> int:
        """Parameters of one primitive: (w0, w1, w2, g) for each joint, then z."""
        return self.n_joints * (self.n_basis + 1) + 1
