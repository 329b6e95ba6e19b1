"""The world's configuration: every constant of ``shared/spec/world.md`` as a validated field.

A run records the configuration it used, so the world is rebuilt exactly from it; nothing in the
world reads a constant from anywhere else.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator

Vec3 = tuple[float, float, float]


class WorldConfig(BaseModel):
    """The arm world (spec: world.md). Defaults are the spec's; (paper) marks the paper's values."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    # The arm (paper: 3 joints, links of 0.33).
    link_length: float = Field(0.33, gt=0)
    n_joints: int = Field(3, ge=1, le=12)
    reset_angles: tuple[float, ...] = (0.0, 0.0, 0.0)
    reset_height: float = 0.0
    floor: float = Field(-0.2, description="z of the floor (paper: motions limited to z > -0.2)")

    # The DMP (Pastor et al. 2009 form).
    K: float = Field(100.0, gt=0)
    D: float = Field(20.0, ge=0)
    alpha: float = Field(4.0, gt=0)
    tau: float = Field(1.0, gt=0)
    dt: float = Field(0.02, gt=0)
    steps: int = Field(50, ge=1, le=10_000, description="time steps of one primitive")
    n_basis: int = Field(3, ge=2, le=50, description="forcing-term basis functions per joint")
    weight_scale: float = Field(math.pi, gt=0)
    goal_scale: float = Field(math.pi, gt=0)

    # Objects.
    pen_rest: Vec3 = (0.0, 0.6, 0.0)
    joystick1_centre: Vec3 = (-0.6, -0.3, 0.2)
    joystick2_centre: Vec3 = (0.6, -0.3, 0.2)
    joystick_half_side: float = Field(0.2, gt=0)
    grab_radius: float = Field(0.15, gt=0)
    break_press: float = Field(0.2, ge=0, description="the pen breaks when press exceeds this")

    @model_validator(mode="after")
    def _fits_workspace(self) -> WorldConfig:
        if self.floor >= 1.0 or self.floor < -1.0:
            raise ValueError("floor must lie in [-1, 1)")
        if len(self.reset_angles) != self.n_joints:
            raise ValueError("reset_angles must have one angle per joint (n_joints)")
        if self.reset_height < self.floor:
            raise ValueError("reset_height must not be below the floor")
        return self

    @property
    def primitive_size(self) -> int:
        """Parameters of one primitive: (w0, w1, w2, g) for each joint, then z."""
        return self.n_joints * (self.n_basis + 1) + 1
