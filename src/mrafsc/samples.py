"""Values the layers hand each other: the desired trajectory at one control instant.

:class:`ReferenceSample` is what a trajectory gives (:mod:`mrafsc.trajectories`) and what a
controller reads (:mod:`mrafsc.controllers`); it lives in the foundation layer so that neither
component imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._validation import FloatArray

__all__ = ["ReferenceSample"]


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """Desired trajectory at one control instant (each of shape (n,)).

    Attributes
    ----------
    q : ndarray
        Desired joint angles q_d (rad).
    qd : ndarray
        Desired joint velocities (rad/s).
    qdd : ndarray
        Desired joint accelerations (rad/s^2).
    """

    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
