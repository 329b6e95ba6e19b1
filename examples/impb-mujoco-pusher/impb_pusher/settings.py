"""The pusher world's settings: how a primitive drives the arm and where the object starts.

Validated at the boundary like every world's (``world.<field>`` in a 422): a run's world section
is this model. The defaults are the README's ("Physics settings").
"""

from __future__ import annotations

from pydantic import BaseModel, Field

from worker.settings_types import FINITE, Integer, Real

__all__ = ["PusherSettings"]


class PusherSettings(BaseModel):
    model_config = FINITE

    steps_per_primitive: Integer = Field(
        50, ge=5, le=500, description="physics steps (0.01 s each) one primitive drives the joints"
    )
    kp: Real = Field(8.0, gt=0, le=100, description="PD stiffness (N m / rad) into the motors")
    kd: Real = Field(0.8, ge=0, le=20, description="PD damping (N m s / rad) into the motors")
    object_x: Real = Field(
        0.70, ge=-0.2, le=1.0, description="the object's fixed start on the table, x (m)"
    )
    object_y: Real = Field(
        -0.45, ge=-0.8, le=0.6, description="the object's fixed start on the table, y (m)"
    )
    object_mass: Real = Field(
        0.1, gt=0, le=10, description="the object's mass (kg; Gymnasium's model: 8e-6)"
    )
    moved: Real = Field(
        0.005, gt=0, le=0.1, description="displacement (m) from which the object counts as moved"
    )
