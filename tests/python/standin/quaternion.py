"""A stand-in for numpy-quaternion (``import quaternion``), which Debian does
not package: the part of its API that habitat and the harnesses use, with its
names and conventions (``np.quaternion(w, x, y, z)`` registered on numpy;
``real``, ``imag``, ``w x y z`` settable; ``inverse()``, ``conjugate()``,
``normalized()``; ``norm()`` the squared magnitude; ``np.normalized``;
``as_float_array``/``from_float_array`` in [w, x, y, z] order). Only for the
tests: it is put on PYTHONPATH of a subprocess that checks agnav's
numpy-quaternion path."""
import numpy as np


class quaternion:  # noqa: N801 - numpy-quaternion's name
    def __init__(self, w=0.0, x=0.0, y=0.0, z=0.0):
        self.w, self.x, self.y, self.z = float(w), float(x), float(y), float(z)

    @property
    def real(self):
        return self.w

    @real.setter
    def real(self, v):
        self.w = float(v)

    @property
    def imag(self):
        return np.array([self.x, self.y, self.z])

    @imag.setter
    def imag(self, v):
        self.x, self.y, self.z = (float(c) for c in v)

    vec = imag

    @property
    def components(self):
        return np.array([self.w, self.x, self.y, self.z])

    def conjugate(self):
        return quaternion(self.w, -self.x, -self.y, -self.z)

    def norm(self):
        return self.w ** 2 + self.x ** 2 + self.y ** 2 + self.z ** 2

    def absolute(self):
        return self.norm() ** 0.5

    def inverse(self):
        n = self.norm()
        return quaternion(self.w / n, -self.x / n, -self.y / n, -self.z / n)

    def normalized(self):
        a = self.absolute()
        return quaternion(self.w / a, self.x / a, self.y / a, self.z / a)

    def __mul__(self, o):
        if isinstance(o, quaternion):
            return quaternion(self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
                              self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
                              self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
                              self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w)
        return quaternion(self.w * o, self.x * o, self.y * o, self.z * o)

    __rmul__ = __mul__

    def __eq__(self, o):
        return isinstance(o, quaternion) and (self.w, self.x, self.y, self.z) == (o.w, o.x, o.y, o.z)

    def __repr__(self):
        return f"quaternion({self.w}, {self.x}, {self.y}, {self.z})"


def as_float_array(q):
    return np.array([q.w, q.x, q.y, q.z])


def from_float_array(a):
    return quaternion(*a)


np.quaternion = quaternion
np.normalized = lambda q: q.normalized()
