"""Pictures of the motion: animations of a run (:func:`animate_result`) and the arm's kinematic
chain they draw (:func:`chain_points`). Matplotlib is imported when a picture is made, on its own
Agg canvas (pyplot and the user's backend are not touched)."""

from .animate import MAX_FRAMES, MotionRecord, animate_result, frame_indices, load_motion_record, plant_for_result
from .kinematics import chain_points, chain_source
from .renderers import RENDERERS, resolve_renderer

__all__ = [
    "MAX_FRAMES",
    "MotionRecord",
    "RENDERERS",
    "animate_result",
    "chain_points",
    "chain_source",
    "frame_indices",
    "load_motion_record",
    "plant_for_result",
    "resolve_renderer",
]
