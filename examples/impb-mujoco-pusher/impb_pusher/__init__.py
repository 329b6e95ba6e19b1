"""A world plugin for impb-lab: Gymnasium's 7-joint Pusher arm and its object, in MuJoCo.

This module is the declaration, light by design (pydantic and numpy): the server imports it for
the world's settings, shape and benchmark. The engine (``impb_pusher.engine``, MuJoCo) is named
by ``implementation`` and imported by workers only (docs/plugins.md, "Two halves").
"""

from __future__ import annotations

from impb_pusher.settings import PusherSettings
from impb_pusher.spaces import MAX_SIZE, benchmark, pusher_shape
from worker.plugins import WorldDeclaration

__all__ = ["MAX_SIZE", "PUSHER", "PusherSettings"]

VERSION = "0.1.0"

PUSHER = WorldDeclaration(
    name="pusher",
    version=VERSION,
    label="MuJoCo Pusher (7 joints, an object on a table)",
    description="Gymnasium's Pusher model in MuJoCo: a 7-joint arm whose primitives are joint "
    "targets tracked by a PD law in its torque motors; the fingertip, the object pushed on the "
    "table, and the push of the last primitive (examples/impb-mujoco-pusher/README.md).",
    settings=PusherSettings,
    shape=pusher_shape,
    benchmark=benchmark,
    implementation="impb_pusher.engine:Pusher",
    # MuJoCo calls glibc's maths (sin, cos, exp), whose code paths are chosen per CPU.
    cpu_independent=False,
    features=frozenset({"sequences", "procedures"}),
    analysis_spaces=(0, 1, 2),
    view="impb_pusher:view/pusher-view.js",
    engine_modules=("impb_pusher.engine", "mujoco"),
    order=10,
)
