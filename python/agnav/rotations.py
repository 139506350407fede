"""Rotations as habitat hands them out: ``np.quaternion`` when numpy-quaternion
(``import quaternion``) is installed, as every habitat harness has it;
otherwise :class:`Quaternion`, a small type with the part of its API that
harnesses use (``w x y z``, ``real``, ``imag``, ``inverse()``,
``conjugate()``, ``normalized()``, ``*``, ``==``).

Wherever a rotation goes in, either type is accepted, and so are habitat's
coefficient lists ``[x, y, z, w]`` (scalar last, as episode files store
them). The choice is made once, when agnav is imported (as habitat-lab
imports numpy-quaternion at its own import).
"""
from __future__ import annotations

import math
from typing import Any, Sequence, Union

import numpy as np

try:  # numpy-quaternion: registers np.quaternion
    import quaternion as _numpy_quaternion  # noqa: F401
    HAVE_NUMPY_QUATERNION = hasattr(np, "quaternion")
except ImportError:
    HAVE_NUMPY_QUATERNION = False


class Quaternion:
    """``w + x i + y j + z k``: the fallback for numpy-quaternion's
    ``np.quaternion(w, x, y, z)``, with its attribute names and arithmetic."""

    __slots__ = ("w", "x", "y", "z")

    def __init__(self, w: float = 0.0, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> None:
        self.w, self.x, self.y, self.z = float(w), float(x), float(y), float(z)

    @property
    def real(self) -> float:
        """The scalar part w."""
        return self.w

    @real.setter
    def real(self, value: float) -> None:
        self.w = float(value)

    @property
    def imag(self) -> np.ndarray:
        """The vector part [x, y, z] (a float64 copy; assign a 3-vector to set it)."""
        return np.array([self.x, self.y, self.z])

    @imag.setter
    def imag(self, value: Sequence[float]) -> None:
        self.x, self.y, self.z = (float(v) for v in np.asarray(value, dtype=np.float64).reshape(3))

    vec = imag

    @property
    def components(self) -> np.ndarray:
        """[w, x, y, z] as float64."""
        return np.array([self.w, self.x, self.y, self.z])

    def conjugate(self) -> "Quaternion":
        """w - x i - y j - z k."""
        return Quaternion(self.w, -self.x, -self.y, -self.z)

    def norm(self) -> float:
        """The squared magnitude w² + x² + y² + z², as numpy-quaternion's norm()."""
        return self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z

    def absolute(self) -> float:
        """The magnitude, as numpy-quaternion's absolute()."""
        return math.sqrt(self.norm())

    def inverse(self) -> "Quaternion":
        """The multiplicative inverse (the conjugate over the squared norm)."""
        n = self.norm()
        if n == 0:
            raise ZeroDivisionError("the zero quaternion has no inverse")
        return Quaternion(self.w / n, -self.x / n, -self.y / n, -self.z / n)

    def normalized(self) -> "Quaternion":
        """This quaternion scaled to unit magnitude."""
        a = self.absolute()
        if a == 0:
            raise ZeroDivisionError("the zero quaternion cannot be normalized")
        return Quaternion(self.w / a, self.x / a, self.y / a, self.z / a)

    def __mul__(self, other: Any) -> "Quaternion":
        if isinstance(other, Quaternion):
            a, b = self, other
            return Quaternion(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                              a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                              a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                              a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w)
        if isinstance(other, (int, float, np.floating, np.integer)):
            s = float(other)
            return Quaternion(self.w * s, self.x * s, self.y * s, self.z * s)
        return NotImplemented

    def __rmul__(self, other: Any) -> "Quaternion":
        if isinstance(other, (int, float, np.floating, np.integer)):
            return self * other
        return NotImplemented

    def __neg__(self) -> "Quaternion":
        return Quaternion(-self.w, -self.x, -self.y, -self.z)

    def __abs__(self) -> float:
        return self.absolute()

    def __eq__(self, other: Any) -> bool:
        if not all(hasattr(other, k) for k in ("w", "x", "y", "z")):
            return NotImplemented
        return (self.w, self.x, self.y, self.z) == (other.w, other.x, other.y, other.z)

    def __hash__(self) -> int:
        return hash((self.w, self.x, self.y, self.z))

    def __repr__(self) -> str:
        return f"quaternion({self.w!r}, {self.x!r}, {self.y!r}, {self.z!r})"


RotationLike = Union[Sequence[float], np.ndarray, Quaternion, Any]


def make_quaternion(w: float, x: float, y: float, z: float) -> Any:
    """``np.quaternion(w, x, y, z)`` with numpy-quaternion, else a :class:`Quaternion`."""
    if HAVE_NUMPY_QUATERNION:
        return np.quaternion(float(w), float(x), float(y), float(z))
    return Quaternion(w, x, y, z)


def is_quaternion(rotation: Any) -> bool:
    """Whether ``rotation`` is a quaternion object (numpy-quaternion's or the fallback)."""
    return all(hasattr(rotation, k) for k in ("w", "x", "y", "z"))


def quaternion_coeffs(rotation: RotationLike) -> np.ndarray:
    """``[x, y, z, w]`` (float64) of a quaternion object or of 4 coefficients
    ``[x, y, z, w]``; ValueError for anything else, naming what it got."""
    if is_quaternion(rotation):
        q = [rotation.x, rotation.y, rotation.z, rotation.w]
    else:
        try:
            q = np.asarray(rotation, dtype=np.float64).reshape(-1).tolist()
        except (TypeError, ValueError):
            raise ValueError(f"a rotation is a quaternion or [x, y, z, w], not {rotation!r}") from None
    if len(q) != 4:
        raise ValueError(f"a rotation is a quaternion or 4 coefficients [x, y, z, w], got {len(q)}")
    return np.asarray(q, dtype=np.float64)


def as_quaternion(rotation: RotationLike) -> Any:
    """The rotation as this installation's quaternion type (see module docstring)."""
    if HAVE_NUMPY_QUATERNION and isinstance(rotation, np.quaternion):
        return rotation
    x, y, z, w = quaternion_coeffs(rotation)
    return make_quaternion(w, x, y, z)


def yaw_of(rotation: RotationLike) -> float:
    """The heading (radians about +Y, left positive) of a rotation about +Y;
    ValueError for a rotation that is not one (agnav's agent only turns about
    +Y: a pitched or rolled body would be rendered level, so it is refused)."""
    x, y, z, w = quaternion_coeffs(rotation)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or abs(norm - 1) > 1e-3:
        raise ValueError(f"a rotation must be a unit quaternion (its norm is {norm:.6g})")
    if max(abs(x), abs(z)) > 1e-3 * norm:
        raise ValueError("agnav's agent turns only about +Y: the rotation has a pitch or roll "
                         f"part (x={x:.4g}, z={z:.4g}), which habitat would render tilted")
    return math.remainder(2 * math.atan2(y, w), 2 * math.pi)


def yaw_quaternion(yaw: float) -> Any:
    """The rotation of heading ``yaw`` (radians about +Y) as habitat-sim's
    agent state holds it: float32 coefficients, in this installation's type."""
    c, s = np.float32(math.cos(yaw / 2)), np.float32(math.sin(yaw / 2))
    return make_quaternion(float(c), 0.0, float(s), 0.0)
