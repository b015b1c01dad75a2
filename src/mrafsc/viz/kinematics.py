"""The points of an arm's kinematic chain, for drawing it.

:func:`chain_points` returns, for a sequence of joint configurations, the base-frame positions of
the chain from the base to the end effector: the base, every joint on the way (controlled or
locked) and the end-effector point that :meth:`forward_kinematics` reports. Lines between
consecutive points are the links of a stick figure.

Where the points come from, in order of preference:

1. a plant method ``chain_points(q) -> ndarray (K, 3)`` (m), the last row the end effector: a
   hand-written plant opts in by defining it;
2. a Pinocchio model (:class:`~mrafsc.plants.URDFRigidBody`, reached as ``plant.rigid_body``):
   the frames from the base to ``ee_frame``, following each frame's parent; joint frames (of
   controlled and of locked joints) become points, link frames coinciding with them do not;
3. :class:`~mrafsc.plants.TwoLinkArm`: base, elbow ``l1 (cos q1, sin q1, 0)``, tip;
4. any other plant: the base origin and ``forward_kinematics(q)`` only (one straight line).

All positions are in metres, in the plant's base frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray

__all__ = ["chain_points", "chain_source"]


def chain_source(plant: Any) -> str:
    """Which of the module's four sources :func:`chain_points` uses for ``plant``.

    Returns
    -------
    str
        ``"plant"``, ``"pinocchio"``, ``"two-link"`` or ``"tip-only"``.
    """
    from ..plants import TwoLinkArm

    if callable(getattr(plant, "chain_points", None)):
        return "plant"
    body = getattr(plant, "rigid_body", plant)
    if hasattr(body, "model") and hasattr(body, "ee_frame"):
        return "pinocchio"
    if isinstance(plant, TwoLinkArm):
        return "two-link"
    if callable(getattr(plant, "forward_kinematics", None)):
        return "tip-only"
    raise TypeError(
        f"Cannot draw a plant of type {type(plant).__name__}: it has neither chain_points(q) nor forward_kinematics(q)."
    )


def _frame_path(model: Any, frame: str) -> list[str] | None:
    """Names of the frames from the root to ``frame`` following each frame's parent, or None if the
    parent links of ``model`` loop (Pinocchio's reduced models can leave a locked joint's frame as
    its own parent)."""
    fid = model.getFrameId(frame)
    seen = {fid}
    path = [fid]
    while fid != 0:
        fid = model.frames[fid].parentFrame
        if fid in seen:
            return None
        seen.add(fid)
        path.append(fid)
    return [model.frames[f].name for f in reversed(path)]


def _pinocchio_chain(body: Any) -> list[int]:
    """Frame ids of ``body.model`` from the base to the end-effector frame: the joint frames on the
    way (of controlled and of locked joints) and the end-effector frame itself."""
    import pinocchio as pin

    model = body.model
    names = _frame_path(model, body.ee_frame)
    if names is None:  # the order comes from the URDF's own (unreduced) tree
        full = pin.buildModelFromUrdf(str(body.path))
        names = _frame_path(full, body.ee_frame)
        if names is None:
            raise ValueError(f"The frames of {str(body.path)!r} do not form a tree (a frame is its own ancestor).")
    joint_types = (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
    ids = [model.getFrameId(name) for name in names]
    keep = [f for f in ids[:-1] if model.frames[f].type in joint_types]
    keep.append(ids[-1])
    return keep


def chain_points(plant: Any, q: Any) -> FloatArray:
    """Base-frame positions of the chain from the base to the end effector.

    Parameters
    ----------
    plant : Plant
        Any plant of mrafsc (see the module docstring for what is drawn for which plant).
    q : array_like, shape (n,) or (F, n)
        Joint configurations (rad, m for prismatic joints).

    Returns
    -------
    ndarray, shape (K, 3) or (F, K, 3)
        Points (m); the first is the base, the last the end effector, equal to
        ``plant.forward_kinematics(q)``. Consecutive points that coincide are kept (K is the same
        for every configuration).
    """
    qs = np.asarray(q, dtype=float)
    single = qs.ndim == 1
    qs = np.atleast_2d(qs)
    n = int(plant.n_joints)
    if qs.ndim != 2 or qs.shape[1] != n:
        raise ValueError(f"q must have shape (n,) or (F, n) with n = {n}. Got shape {np.shape(q)} instead.")
    source = chain_source(plant)
    if source == "plant":
        out = np.stack([np.asarray(plant.chain_points(qk), dtype=float) for qk in qs])
    elif source == "pinocchio":
        import pinocchio as pin

        body = getattr(plant, "rigid_body", plant)
        model = body.model
        data = model.createData()
        frames = _pinocchio_chain(body)
        out = np.empty((qs.shape[0], len(frames), 3))
        for k, qk in enumerate(qs):
            pin.framesForwardKinematics(model, data, qk)
            for j, f in enumerate(frames):
                out[k, j] = data.oMf[f].translation
    elif source == "two-link":
        l1 = float(plant.lengths[0])
        out = np.zeros((qs.shape[0], 3, 3))
        out[:, 1, 0] = l1 * np.cos(qs[:, 0])
        out[:, 1, 1] = l1 * np.sin(qs[:, 0])
        out[:, 2] = np.stack([plant.forward_kinematics(qk) for qk in qs])
    else:
        out = np.zeros((qs.shape[0], 2, 3))
        out[:, 1] = np.stack([np.asarray(plant.forward_kinematics(qk), dtype=float) for qk in qs])
    if out.ndim != 3 or out.shape[2] != 3 or out.shape[1] < 2:
        raise ValueError(f"The chain of a plant must be (K >= 2, 3) points per configuration. Got {out.shape[1:]}.")
    return out[0] if single else out
