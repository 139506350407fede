"""The measures of habitat-lab 0.1.7 and VLN-CE, registered under their TYPE
names, with their formulas, update order and dependencies; positions are
agnav's (double precision), DTW is agnav's metric code (FastDTW radius 1 as
the ``fastdtw`` package, with ``NDTW.FDTW: True``, VLN-CE's default), and
nDTW's reference is the dataset's gt locations (its ``reference_path`` with a
warning when it has no gt), so ``GT_PATH`` and ``SPLIT`` mean nothing here.
"""
from __future__ import annotations

import math
import warnings
from typing import Any, Dict, List, Optional

import numpy as np

from . import _agnav
from .config import ConfigError, ConfigView, check_keys, number
from .task import Measure, registry


def _here(sim: Any) -> List[float]:
    return sim._position()


class _Measure(Measure):
    """Base of agnav's measures: keeps sim and config, checks the node's keys."""

    KEYS = ("TYPE",)
    IGNORED: Dict[str, Any] = {}
    cls_uuid = ""

    def __init__(self, *args: Any, sim: Any, config: ConfigView, **kwargs: Any) -> None:
        check_keys(config, self.KEYS, self.IGNORED, stacklevel=6)
        self._sim = sim
        self._config = config
        if "SUCCESS_DISTANCE" in self.KEYS and "SUCCESS_DISTANCE" in config:
            self._radius = number(config, "SUCCESS_DISTANCE", 0, 1000)
        super().__init__()

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return self.cls_uuid

    def _distance(self, task: Any) -> float:
        return task.measurements.measures[DistanceToGoal.cls_uuid].get_metric()


@registry.register_measure
class DistanceToGoal(_Measure):
    """Geodesic metres to the nearest goal; recomputed when the agent moved
    more than 1e-4 m (habitat's np.allclose)."""

    cls_uuid = "distance_to_goal"
    KEYS = ("TYPE", "DISTANCE_TO")

    def reset_metric(self, episode: Any, *args: Any, **kwargs: Any) -> None:
        """Measures from the start."""
        if self._config.get("DISTANCE_TO", "POINT") != "POINT":
            raise ConfigError(f"{self._config.path}.DISTANCE_TO: agnav's episodes have goal "
                              "points only (POINT)")
        self._previous: Optional[np.ndarray] = None
        self._metric = None
        self.update_metric(episode=episode)

    def update_metric(self, episode: Any, *args: Any, **kwargs: Any) -> None:
        """The distance from the agent's position."""
        here = np.asarray(_here(self._sim))
        if self._previous is None or not np.allclose(self._previous, here, atol=1e-4):
            self._metric = self._sim.geodesic_distance(here, [g.position for g in episode.goals])
            self._previous = here


@registry.register_measure
class Success(_Measure):
    """1.0 when STOP was called within SUCCESS_DISTANCE (strictly) of the goal."""

    cls_uuid = "success"
    KEYS = ("TYPE", "SUCCESS_DISTANCE")

    def reset_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Needs DistanceToGoal before it."""
        task.measurements.check_measure_dependencies(self.uuid, [DistanceToGoal.cls_uuid])
        self.update_metric(episode=episode, task=task)

    def update_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Success so far."""
        stopped = getattr(task, "is_stop_called", False)
        self._metric = 1.0 if stopped and self._distance(task) < self._radius else 0.0


class _PathMeasure(_Measure):
    def _start_path(self) -> None:
        self._previous_position = np.asarray(_here(self._sim))
        self._walked = 0.0

    def _walk(self) -> None:
        here = np.asarray(_here(self._sim))
        self._walked += float(np.linalg.norm(here - self._previous_position))
        self._previous_position = here


@registry.register_measure
class SPL(_PathMeasure):
    """success x d0 / max(d0, path length), d0 the distance at reset."""

    cls_uuid = "spl"
    KEYS = ("TYPE", "SUCCESS_DISTANCE")  # VLN-CE's yaml sets it; SPL reads Success's

    def reset_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Needs DistanceToGoal and Success before it."""
        task.measurements.check_measure_dependencies(
            self.uuid, [DistanceToGoal.cls_uuid, Success.cls_uuid])
        self._start_path()
        self._d0 = self._distance(task)
        self.update_metric(episode=episode, task=task)

    def update_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """SPL so far."""
        self._walk()
        success = task.measurements.measures[Success.cls_uuid].get_metric()
        self._metric = success * (self._d0 / max(self._d0, self._walked))


@registry.register_measure
class SoftSPL(SPL):
    """max(0, 1 - d / d0) x d0 / max(d0, path length)."""

    cls_uuid = "softspl"

    def reset_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Needs DistanceToGoal before it."""
        task.measurements.check_measure_dependencies(self.uuid, [DistanceToGoal.cls_uuid])
        self._start_path()
        self._d0 = self._distance(task)
        self.update_metric(episode=episode, task=task)

    def update_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Soft SPL so far."""
        self._walk()
        soft = max(0.0, 1 - self._distance(task) / self._d0)
        self._metric = soft * (self._d0 / max(self._d0, self._walked))


@registry.register_measure
class PathLength(_PathMeasure):
    """Summed Euclidean metres between consecutive step positions."""

    cls_uuid = "path_length"

    def reset_metric(self, *args: Any, **kwargs: Any) -> None:
        """0 at the start."""
        self._start_path()
        self._metric = 0.0

    def update_metric(self, *args: Any, **kwargs: Any) -> None:
        """Adds the last step."""
        self._walk()
        self._metric = self._walked


@registry.register_measure
class OracleNavigationError(_Measure):
    """The least distance to the goal so far."""

    cls_uuid = "oracle_navigation_error"

    def reset_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Needs DistanceToGoal before it."""
        task.measurements.check_measure_dependencies(self.uuid, [DistanceToGoal.cls_uuid])
        self._metric = math.inf
        self.update_metric(episode=episode, task=task)

    def update_metric(self, episode: Any, task: Any, **kwargs: Any) -> None:
        """min(so far, now)."""
        self._metric = min(self._metric, self._distance(task))


@registry.register_measure
class OracleSuccess(_Measure):
    """1.0 once the agent has been within SUCCESS_DISTANCE of the goal."""

    cls_uuid = "oracle_success"
    KEYS = ("TYPE", "SUCCESS_DISTANCE")

    def reset_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Needs DistanceToGoal before it."""
        task.measurements.check_measure_dependencies(self.uuid, [DistanceToGoal.cls_uuid])
        self._metric = 0.0
        self.update_metric(episode=episode, task=task)

    def update_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Oracle success so far."""
        self._metric = float(bool(self._metric) or self._distance(task) < self._radius)


@registry.register_measure
class OracleSPL(_Measure):
    """The largest SPL so far."""

    cls_uuid = "oracle_spl"

    def reset_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Needs SPL before it."""
        task.measurements.check_measure_dependencies(self.uuid, ["spl"])
        self._metric = 0.0

    def update_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """max(so far, SPL now)."""
        self._metric = max(self._metric, task.measurements.measures["spl"].get_metric())


@registry.register_measure
class StepsTaken(_Measure):
    """Actions taken (STOP included): one per Env.step."""

    cls_uuid = "steps_taken"

    def reset_metric(self, *args: Any, **kwargs: Any) -> None:
        """0 at the start."""
        self._metric = 0.0

    def update_metric(self, *args: Any, **kwargs: Any) -> None:
        """One more."""
        self._metric += 1.0


@registry.register_measure
class Collisions(_Measure):
    """habitat-lab's {count, is_collision}: None until the first step."""

    cls_uuid = "collisions"

    def reset_metric(self, *args: Any, **kwargs: Any) -> None:
        """None at the start."""
        self._metric = None

    def update_metric(self, *args: Any, **kwargs: Any) -> None:
        """Counts the step if it collided."""
        if self._metric is None:
            self._metric = {"count": 0, "is_collision": False}
        self._metric["is_collision"] = False
        if self._sim.previous_step_collided:
            self._metric["count"] += 1
            self._metric["is_collision"] = True


def reference_of(episode: Any) -> List[List[float]]:
    """The locations nDTW is measured against: the dataset's gt, else the
    episode's reference_path (with a warning)."""
    d = episode.as_dict()
    if "gt" in d:
        return d["gt"]["locations"]
    warnings.warn(f"episode {episode.episode_id} has no gt (ingest its *_gt.json.gz): nDTW "
                  "is measured against its sparse reference_path", UserWarning, stacklevel=6)
    return episode.reference_path


@registry.register_measure
class NDTW(_Measure):
    """exp(-DTW(positions, gt) / (len(gt) x SUCCESS_DISTANCE)), positions
    taken after each step, a repeat of the last one skipped."""

    cls_uuid = "ndtw"
    KEYS = ("TYPE", "FDTW", "SUCCESS_DISTANCE")
    IGNORED = {"GT_PATH": ("data/datasets/R2R_VLNCE_v1-3_preprocessed/{split}/{split}_gt.json.gz",
                           "the gt is the dataset's"),
               "SPLIT": ("val_seen", "the gt is the episode's own")}

    def reset_metric(self, episode: Any, *args: Any, **kwargs: Any) -> None:
        """Loads the episode's gt locations."""
        self._method = "fast" if self._config.get("FDTW", True) else "exact"
        self._gt = reference_of(episode)
        self._locations: List[List[float]] = []
        self.update_metric(episode=episode)

    def update_metric(self, *args: Any, **kwargs: Any) -> None:
        """nDTW of the positions so far."""
        here = _here(self._sim)
        if self._locations and here == self._locations[-1]:
            return
        self._locations.append(here)
        cost = _agnav.dtw(self._locations, self._gt, self._method)
        self._metric = math.exp(-cost / (len(self._gt) * self._radius))


@registry.register_measure
class SDTW(_Measure):
    """success x nDTW."""

    cls_uuid = "sdtw"
    KEYS = ("TYPE", "SUCCESS_DISTANCE", "FDTW")
    IGNORED = {"GT_PATH": NDTW.IGNORED["GT_PATH"], "SPLIT": NDTW.IGNORED["SPLIT"]}

    def reset_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """Needs NDTW and Success before it."""
        task.measurements.check_measure_dependencies(self.uuid, [NDTW.cls_uuid, Success.cls_uuid])
        self.update_metric(episode=episode, task=task)

    def update_metric(self, episode: Any, task: Any, *args: Any, **kwargs: Any) -> None:
        """SDTW so far."""
        m = task.measurements.measures
        self._metric = m[Success.cls_uuid].get_metric() * m[NDTW.cls_uuid].get_metric()


class _NotProvided(Measure):
    def __init__(self, *args: Any, config: ConfigView, **kwargs: Any) -> None:
        raise ConfigError(f"{config.path} ({config.TYPE}): agnav does not draw habitat's top-down "
                          "maps; remove it from TASK.MEASUREMENTS (agnav review draws "
                          "trajectories on its own map)")


registry.register_measure(type("TopDownMap", (_NotProvided,), {"__doc__": "Not provided."}))
registry.register_measure(type("TopDownMapVLNCE", (_NotProvided,), {"__doc__": "Not provided."}))
