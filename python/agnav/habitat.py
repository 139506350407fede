"""habitat-sim's navigation names, and the habitat-lab utilities harnesses
import beside them, over agnav: a harness written against
``habitat_sim.PathFinder``, ``ShortestPath``, ``MultiGoalShortestPath``,
habitat-lab's agent state, ``habitat.utils.geometry_utils``,
``habitat.tasks.utils`` and ``habitat.sims.habitat_simulator.actions``
(``HabitatSimActions``) ports by changing its imports. ``HabitatSim`` is
:class:`agnav.Simulator`.

The answers are those of agnav's habitat-exact queries (``nav.query:
habitat``: habitat-sim's PathFinder query for query). Points are float32
numpy arrays of 3 (metres, +Y up); nothing found is a point of NaNs; no path
is ``inf``.

Rotations come back as ``np.quaternion`` when numpy-quaternion is installed,
else as :class:`agnav.rotations.Quaternion` (same attribute names); either,
or habitat's ``[x, y, z, w]`` coefficients, is accepted where one goes in.
"""
from __future__ import annotations

import math
from typing import Any, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np

from .actions import (ActionSpec, ActuationSpec, AgentConfiguration,  # noqa: F401
                      HabitatSimActions, HabitatSimActionsSingleton)
from .geometry import (agent_state_target2ref, angle_between_quaternions,  # noqa: F401
                       cartesian_to_polar, quaternion_from_coeff, quaternion_from_two_vectors,
                       quaternion_rotate_vector, quaternion_to_list, quaternion_to_rotation)
from .rotations import (Quaternion, RotationLike, as_quaternion, make_quaternion,  # noqa: F401
                        quaternion_coeffs, yaw_of, yaw_quaternion)

Vector = Union[Sequence[float], np.ndarray]
# a quaternion (numpy-quaternion's or agnav's) or [x, y, z, w] coefficients
Rotation = RotationLike


def _vec(p: Vector) -> np.ndarray:
    return np.asarray(p, dtype=np.float32).reshape(3)


def _tuple(p: Vector) -> Tuple[float, float, float]:
    a = np.asarray(p, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


class AgentState:
    """habitat-lab's agent state: ``position`` (float32 [x, y, z], the base)
    and ``rotation`` (a quaternion: ``np.quaternion`` with numpy-quaternion,
    else :class:`Quaternion`); ``yaw`` is agnav's heading in radians
    (2 atan2(y, w)). Unpacks as ``position, rotation``."""

    def __init__(self, position: Vector, rotation: Rotation) -> None:
        self.position = _vec(position)
        self.rotation = as_quaternion(rotation)

    @property
    def yaw(self) -> float:
        """The heading in radians about +Y (positive left): 2 atan2(y, w)."""
        return float(math.remainder(2 * math.atan2(self.rotation.y, self.rotation.w), 2 * math.pi))

    def __iter__(self) -> Iterator[Any]:
        return iter((self.position, self.rotation))

    def __repr__(self) -> str:
        return f"AgentState(position={self.position.tolist()}, rotation={self.rotation!r})"


class ShortestPath:
    """habitat-sim's ShortestPath: set ``requested_start`` and
    ``requested_end``, pass it to ``PathFinder.find_path``, read ``points``
    and ``geodesic_distance`` (inf when there is no path)."""

    def __init__(self) -> None:
        self.requested_start: np.ndarray = np.zeros(3, dtype=np.float32)
        self.requested_end: np.ndarray = np.zeros(3, dtype=np.float32)
        self.points: List[np.ndarray] = []
        self.geodesic_distance: float = math.inf


class MultiGoalShortestPath:
    """habitat-sim's MultiGoalShortestPath: the shortest path from
    ``requested_start`` to the nearest of ``requested_ends``."""

    def __init__(self) -> None:
        self.requested_start: np.ndarray = np.zeros(3, dtype=np.float32)
        self.requested_ends: List[np.ndarray] = []
        self.points: List[np.ndarray] = []
        self.geodesic_distance: float = math.inf


class HitRecord:
    """habitat-sim's HitRecord of ``closest_obstacle_surface_point``."""

    def __init__(self, hit_pos: Vector, hit_normal: Vector, hit_dist: float) -> None:
        self.hit_pos = _vec(hit_pos)
        self.hit_normal = _vec(hit_normal)
        self.hit_dist = float(hit_dist)


class PathFinder:
    """habitat_sim.nav.PathFinder over one agnav scene's navmesh (a
    Simulator's ``pathfinder``). Safe from several threads: calls go through
    the simulator's lock."""

    def __init__(self, native: Any) -> None:
        self._pf = native  # agnav._agnav.PathFinder

    # habitat-sim's names -----------------------------------------------------
    @property
    def is_loaded(self) -> bool:
        """Always True: a Simulator's navmesh is loaded with its scene."""
        return True

    @property
    def num_islands(self) -> int:
        """The navmesh's islands (connected components), as habitat-sim counts them."""
        return self._pf._num_islands()

    @property
    def navigable_area(self) -> float:
        """The walkable polygons' 3-D area in m^2."""
        return self._pf._island_area(-1)

    def island_area(self, island_index: int = -1) -> float:
        """One island's walkable 3-D area in m^2 (-1: all of them)."""
        return self._pf._island_area(int(island_index))

    def get_bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        """The navmesh's (lower, upper) corners, float32 [x, y, z] each."""
        lo, hi = self._pf._bounds()
        return _vec(lo), _vec(hi)

    def find_path(self, path: Union[ShortestPath, MultiGoalShortestPath, Vector],
                  end: Optional[Vector] = None) -> Union[bool, List[Tuple[float, float, float]]]:
        """``find_path(ShortestPath | MultiGoalShortestPath) -> bool``, filling
        ``path.points`` and ``path.geodesic_distance``, as habitat-sim. (agnav's
        older ``find_path(a, b)`` -> list of corner points is kept.)"""
        if end is not None:
            return self._pf.find_path(_tuple(path), _tuple(end))
        if isinstance(path, MultiGoalShortestPath):
            ends = [_tuple(e) for e in path.requested_ends]
        elif isinstance(path, ShortestPath):
            ends = [_tuple(path.requested_end)]
        else:
            raise TypeError("find_path takes a ShortestPath or a MultiGoalShortestPath")
        if not ends:
            raise ValueError("the path has no requested ends")
        distance, points = self._pf._find_path(_tuple(path.requested_start), ends)
        path.geodesic_distance = float(distance)
        path.points = [_vec(p) for p in points]
        return math.isfinite(distance)

    def geodesic_distance(self, a: Vector, b: Union[Vector, Sequence[Vector]]) -> float:
        """agnav's extra: the geodesic distance from ``a`` to ``b``, or to the
        nearest of a list of points (habitat-lab's ``geodesic_distance``)."""
        ends = np.asarray(b, dtype=np.float64)
        ends = [ends] if ends.ndim == 1 else list(ends)
        return float(self._pf._find_path(_tuple(a), [_tuple(e) for e in ends])[0])

    def snap_point(self, point: Vector, island_index: int = -1) -> np.ndarray:
        """The nearest navmesh point (of island ``island_index`` when given);
        NaNs when none is within habitat's (2, 4, 2) m box."""
        return _vec(self._pf._snap_point(_tuple(point), int(island_index)))

    def is_navigable(self, pt: Vector, max_y_delta: float = 0.5) -> bool:
        """Whether ``pt`` is on the navmesh as habitat-sim says it: within 1 cm
        of it across and ``max_y_delta`` metres of its floor."""
        return self._pf.is_navigable(_tuple(pt), float(max_y_delta))

    def island_radius(self, pt: Vector) -> float:
        """The radius (m) of the point's island, as habitat-sim's; 0 off the navmesh."""
        return self._pf.island_radius(_tuple(pt))

    def get_island(self, pt: Vector) -> int:
        """The island index of the point (-1 off the navmesh)."""
        return self._pf.island(_tuple(pt))

    island = get_island

    def distance_to_closest_obstacle(self, pt: Vector, max_search_radius: float = 2.0) -> float:
        """Metres from the snapped point to the navmesh boundary, searched within
        ``max_search_radius`` (returned when none is nearer)."""
        return self._pf.distance_to_closest_obstacle(_tuple(pt), float(max_search_radius))

    def closest_obstacle_surface_point(self, pt: Vector, max_search_radius: float = 2.0) -> HitRecord:
        """The nearest boundary point, its normal and distance, as habitat-sim's HitRecord."""
        pos, normal, dist = self._pf._closest_obstacle(_tuple(pt), float(max_search_radius))
        return HitRecord(pos, normal, dist)

    def try_step(self, start: Vector, end: Vector) -> np.ndarray:
        """Where a step from ``start`` towards ``end`` lands, sliding along walls."""
        return _vec(self._pf._try_step(_tuple(start), _tuple(end), True))

    def try_step_no_sliding(self, start: Vector, end: Vector) -> np.ndarray:
        """The step without sliding: it stops where it first meets a wall (an
        approximation of habitat-sim's, whose no-sliding step is in its own
        fork of Detour)."""
        return _vec(self._pf._try_step(_tuple(start), _tuple(end), False))

    def seed(self, new_seed: int) -> None:
        """Seeds get_random_navigable_point's stream (agnav's own generator:
        reproducible, but not habitat's numbers)."""
        self._pf._seed(int(new_seed) & 0xFFFFFFFFFFFFFFFF)

    def get_random_navigable_point(self, max_tries: int = 10, island_index: int = -1) -> np.ndarray:
        """A point uniform over the walkable area (of one island when given);
        NaNs when none can be drawn."""
        return _vec(self._pf._random_navigable_point(int(max_tries), int(island_index)))

    def get_topdown_view(self, meters_per_pixel: float, height: float) -> np.ndarray:
        """A bool map (rows along z, columns along x over the bounds) of
        ``is_navigable`` at ``height``, as habitat-sim's."""
        return self._pf._topdown_view(float(meters_per_pixel), float(height))


def __getattr__(name: str) -> Any:
    # habitat-lab's HabitatSim is agnav.Simulator (defined over this module).
    if name == "HabitatSim":
        from .simulator import Simulator
        return Simulator
    raise AttributeError(f"module 'agnav.habitat' has no attribute {name!r}")
