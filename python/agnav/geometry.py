"""habitat-lab 0.1.7's rotation and polar utilities (``habitat.utils.geometry_utils``
and ``habitat.tasks.utils``), over either quaternion type of
:mod:`agnav.rotations`. Same formulas, same return types: quaternions come
back as this installation's type, vectors as float64 arrays. Each also takes
habitat's ``[x, y, z, w]`` coefficient lists where it takes a quaternion.
"""
from __future__ import annotations

from typing import Any, List, Sequence, Tuple

import numpy as np

from .rotations import RotationLike, as_quaternion, make_quaternion, quaternion_coeffs

EPSILON = 1e-8


def quaternion_from_coeff(coeffs: Sequence[float]) -> Any:
    """A quaternion from coefficients ``[x, y, z, w]`` (habitat's episode order)."""
    c = np.asarray(coeffs, dtype=np.float64).reshape(-1)
    if c.size != 4:
        raise ValueError(f"coeffs must be 4 numbers [x, y, z, w], got {c.size}")
    return make_quaternion(c[3], c[0], c[1], c[2])


def quaternion_to_list(q: RotationLike) -> List[float]:
    """``[x, y, z, w]`` of a quaternion, as habitat-lab's (``q.imag + [q.real]``)."""
    return quaternion_coeffs(q).tolist()


def quaternion_rotate_vector(quat: RotationLike, v: Sequence[float]) -> np.ndarray:
    """``v`` rotated by ``quat``: the vector part of ``quat * (0, v) * quat^-1``."""
    q = as_quaternion(quat)
    x, y, z = np.asarray(v, dtype=np.float64).reshape(3)
    return np.asarray((q * make_quaternion(0.0, x, y, z) * q.inverse()).imag, dtype=np.float64)


def angle_between_quaternions(q1: RotationLike, q2: RotationLike) -> float:
    """The (positive) angle in radians of the rotation from q1 to q2."""
    dq = as_quaternion(q1).conjugate() * as_quaternion(q2)
    return float(2 * np.arctan2(np.linalg.norm(np.asarray(dq.imag, dtype=np.float64)),
                                abs(float(dq.real))))


def quaternion_from_two_vectors(v0: Sequence[float], v1: Sequence[float]) -> Any:
    """The rotation that takes the direction of v0 to that of v1 (habitat-lab's
    formula, with its SVD axis when they are opposite)."""
    v0 = np.asarray(v0, dtype=np.float64)
    v1 = np.asarray(v1, dtype=np.float64)
    v0 = v0 / np.linalg.norm(v0)
    v1 = v1 / np.linalg.norm(v1)
    c = float(v0.dot(v1))
    if c < (-1 + EPSILON):  # opposite: any axis perpendicular to both
        c = max(c, -1)
        _, _, vh = np.linalg.svd(np.stack([v0, v1], 0), full_matrices=True)
        w2 = (1 + c) * 0.5
        axis = vh.T[:, 2] * np.sqrt(1 - w2)
        return make_quaternion(np.sqrt(w2), *axis)
    axis = np.cross(v0, v1)
    s = np.sqrt((1 + c) * 2)
    return make_quaternion(s * 0.5, *(axis / s))


def agent_state_target2ref(ref_agent_state: Sequence[Any],
                           target_agent_state: Sequence[Any]) -> Tuple[Any, np.ndarray]:
    """The target ``[rotation, position]`` in the frame of the reference
    ``[rotation, position]`` (habitat-lab's): (rotation, position)."""
    ref_rotation, ref_position = ref_agent_state
    target_rotation, target_position = target_agent_state
    if len(ref_position) != 3 or len(target_position) != 3:
        raise ValueError("agent states are [rotation, position] with 3-D positions")
    ref = as_quaternion(ref_rotation).normalized()
    target = as_quaternion(target_rotation).normalized()
    offset = np.asarray(target_position, dtype=np.float64) - np.asarray(ref_position, dtype=np.float64)
    return ref.inverse() * target, quaternion_rotate_vector(ref.inverse(), offset)


def cartesian_to_polar(x: float, y: float) -> Tuple[float, float]:
    """(rho, phi) of the point (x, y): habitat.tasks.utils.cartesian_to_polar."""
    return np.sqrt(x ** 2 + y ** 2), np.arctan2(y, x)


def quaternion_to_rotation(q_r: float, q_i: float, q_j: float, q_k: float) -> np.ndarray:
    """The 3x3 float32 rotation matrix of the unit quaternion (q_r, q_i, q_j, q_k)."""
    return np.array([
        [1 - 2 * (q_j ** 2 + q_k ** 2), 2 * (q_i * q_j - q_k * q_r), 2 * (q_i * q_k + q_j * q_r)],
        [2 * (q_i * q_j + q_k * q_r), 1 - 2 * (q_i ** 2 + q_k ** 2), 2 * (q_j * q_k - q_i * q_r)],
        [2 * (q_i * q_k - q_j * q_r), 2 * (q_j * q_k + q_i * q_r), 1 - 2 * (q_i ** 2 + q_j ** 2)],
    ], dtype=np.float32)
