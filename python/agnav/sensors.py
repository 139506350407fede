"""The sensors of habitat-lab 0.1.7 and VLN-CE that agnav provides, registered
under their habitat TYPE names:

- simulator sensors (``SIMULATOR.<NAME>`` listed in ``AGENT_0.SENSORS``):
  ``HabitatSimRGBSensor`` and ``HabitatSimDepthSensor``, each of its own
  ``WIDTH``, ``HEIGHT``, ``HFOV``, ``POSITION`` [right, up, back] metres in
  the agent's frame and ``ORIENTATION`` [pitch, yaw, roll] radians (yaw only:
  agnav's cameras are level), and ``UUID``;
- task sensors (``TASK.SENSORS``): ``InstructionSensor``,
  ``ShortestPathSensor``, ``VLNOracleProgressSensor``, ``HeadingSensor``,
  ``CompassSensor``, ``GPSSensor``, ``GlobalGPSSensor``.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Tuple

import numpy as np

from .config import SENSOR_DEFAULTS, ConfigError, ConfigView, check_keys, number
from .geometry import cartesian_to_polar, quaternion_rotate_vector
from .rotations import as_quaternion
from .task import Sensor, SensorTypes, registry

_VISUAL_KEYS = ("TYPE", "UUID", "WIDTH", "HEIGHT", "HFOV", "POSITION", "ORIENTATION")


def _triple(cfg: ConfigView, key: str) -> Tuple[float, float, float]:
    value = cfg.get(key, SENSOR_DEFAULTS[key])
    try:
        x, y, z = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{cfg.path}.{key} must be 3 numbers, not {value!r}") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise ConfigError(f"{cfg.path}.{key} must be finite, not {value!r}")
    return x, y, z


class VisualSensor(Sensor):
    """A camera of the simulator: ``geometry`` is what it renders (size, HFOV,
    height, yaw offset, right and back offsets); the simulator renders each
    geometry once per observation and hands the raw arrays to the sensors."""

    sim_sensor_type = "COLOR"

    def __init__(self, *args: Any, config: ConfigView, **kwargs: Any) -> None:
        check_keys(config, self._keys())
        # A node a harness made with only some keys: habitat's sensor defaults.
        width = int(number(config, "WIDTH", 1, 8192, SENSOR_DEFAULTS["WIDTH"]))
        height = int(number(config, "HEIGHT", 1, 8192, SENSOR_DEFAULTS["HEIGHT"]))
        hfov = number(config, "HFOV", 1, 179, SENSOR_DEFAULTS["HFOV"])
        right, up, back = _triple(config, "POSITION")
        pitch, yaw, roll = _triple(config, "ORIENTATION")
        if pitch != 0 or roll != 0:
            raise ConfigError(f"{config.path}.ORIENTATION {[pitch, yaw, roll]}: agnav renders level "
                              "cameras (pitch and roll must be 0; yaw turns the camera)")
        if not 0 <= up <= 10:
            raise ConfigError(f"{config.path}.POSITION height {up} must be in [0, 10] metres")
        self.geometry = (width, height, hfov, up, yaw, right, back)
        super().__init__(*args, config=config, **kwargs)

    def _keys(self) -> Tuple[str, ...]:
        return _VISUAL_KEYS

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.COLOR

    def get_observation(self, sim_obs: Dict[str, Any], *args: Any, **kwargs: Any) -> Any:
        """The raw render of this sensor."""
        obs = sim_obs.get(self.uuid)
        assert obs is not None, f"Observation corresponding to {self.uuid} not present"
        return obs


@registry.register_sensor
class HabitatSimRGBSensor(VisualSensor):
    """habitat-lab's RGB camera: HxWx3 uint8 (uuid ``rgb``)."""

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "rgb"


@registry.register_sensor
class HabitatSimDepthSensor(VisualSensor):
    """habitat-lab's depth camera: HxWx1 float32, clipped to [MIN_DEPTH,
    MAX_DEPTH] (no surface reads MIN_DEPTH) and, with NORMALIZE_DEPTH,
    scaled to [0, 1] (uuid ``depth``)."""

    sim_sensor_type = "DEPTH"

    def __init__(self, *args: Any, config: ConfigView, **kwargs: Any) -> None:
        self.min_depth = number(config, "MIN_DEPTH", 0, 1000, 0.0)
        self.max_depth = number(config, "MAX_DEPTH", 0, 1000, 10.0)
        if not self.min_depth < self.max_depth:
            raise ConfigError(f"{config.path}: MIN_DEPTH {self.min_depth} must be below "
                              f"MAX_DEPTH {self.max_depth}")
        self.normalize = bool(config.get("NORMALIZE_DEPTH", True))
        super().__init__(*args, config=config, **kwargs)

    def _keys(self) -> Tuple[str, ...]:
        return _VISUAL_KEYS + ("MIN_DEPTH", "MAX_DEPTH", "NORMALIZE_DEPTH")

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "depth"

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.DEPTH

    def get_observation(self, sim_obs: Dict[str, Any], *args: Any, **kwargs: Any) -> np.ndarray:
        """The clipped (and normalised) depth, HxWx1 float32."""
        depth = super().get_observation(sim_obs)
        np.clip(depth, self.min_depth, self.max_depth, out=depth)  # in place: the render's own
        if self.normalize:
            depth -= np.float32(self.min_depth)
            depth *= np.float32(1.0 / (self.max_depth - self.min_depth))
        return depth[:, :, None]


@registry.register_sensor
class HabitatSimSemanticSensor(VisualSensor):
    """habitat-lab's semantic camera, which agnav cannot render: making one raises."""

    def __init__(self, *args: Any, config: ConfigView, **kwargs: Any) -> None:
        raise ConfigError(f"{config.path}: agnav has no semantic sensor (scenes carry no "
                          "instance labels); remove it from AGENT_0.SENSORS")


@registry.register_sensor
class InstructionSensor(Sensor):
    """habitat-lab's VLN InstructionSensor: {text, tokens, trajectory_id}."""

    def __init__(self, *args: Any, config: Any = None, **kwargs: Any) -> None:
        super().__init__(config=config)

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "instruction"

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.TOKEN_IDS

    def get_observation(self, *args: Any, episode: Any, **kwargs: Any) -> Dict[str, Any]:
        """The episode's instruction."""
        return {"text": episode.instruction.instruction_text,
                "tokens": episode.instruction.instruction_tokens,
                "trajectory_id": episode.trajectory_id}


class _SimSensor(Sensor):
    def __init__(self, *args: Any, sim: Any, config: Any = None, **kwargs: Any) -> None:
        self._sim = sim
        super().__init__(config=config)


@registry.register_sensor
class ShortestPathSensor(_SimSensor):
    """VLN-CE's ShortestPathSensor: [the gt follower's next action] toward the
    goal (STOP within GOAL_RADIUS metres)."""

    def __init__(self, *args: Any, sim: Any, config: ConfigView, **kwargs: Any) -> None:
        from .follower import ShortestPathFollower
        check_keys(config, ("TYPE", "GOAL_RADIUS", "USE_ORIGINAL_FOLLOWER"))
        if config.get("USE_ORIGINAL_FOLLOWER"):
            raise ConfigError(f"{config.path}.USE_ORIGINAL_FOLLOWER: agnav has the "
                              "geodesic-path follower only")
        super().__init__(sim=sim, config=config)
        self.follower = ShortestPathFollower(sim, number(config, "GOAL_RADIUS", 0, 100),
                                             return_one_hot=False)

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "shortest_path_sensor"

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.TENSOR

    def get_observation(self, *args: Any, episode: Any, **kwargs: Any) -> np.ndarray:
        """[next action id] (0, STOP, at the goal)."""
        action = self.follower.get_next_action(episode.goals[0].position)
        return np.array([0 if action is None else action])


@registry.register_sensor
class VLNOracleProgressSensor(_SimSensor):
    """VLN-CE's oracle progress: (d0 - d) / d0 with d0 the episode's geodesic
    distance and d the agent's to the goal."""

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "progress"

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.MEASUREMENT

    def get_observation(self, *args: Any, episode: Any, **kwargs: Any) -> float:
        """Progress along the geodesic, 1 at the goal."""
        here = self._sim.get_agent_state().position.tolist()
        d = self._sim.geodesic_distance(here, episode.goals[0].position)
        d0 = episode.info["geodesic_distance"]
        return (d0 - d) / d0


def _heading(rotation: Any) -> float:
    v = quaternion_rotate_vector(as_quaternion(rotation).inverse(), np.array([0, 0, -1]))
    return float(cartesian_to_polar(-v[2], v[0])[1])


@registry.register_sensor
class HeadingSensor(_SimSensor):
    """habitat-lab's HeadingSensor: [heading] float32, radians."""

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "heading"

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.HEADING

    def get_observation(self, *args: Any, **kwargs: Any) -> np.ndarray:
        """[heading] of the agent's rotation."""
        return np.array([_heading(self._sim.get_agent_state().rotation)], dtype=np.float32)


@registry.register_sensor(name="CompassSensor")
class EpisodicCompassSensor(_SimSensor):
    """habitat-lab's CompassSensor: [heading relative to the episode's start]."""

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "compass"

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.HEADING

    def get_observation(self, *args: Any, episode: Any, **kwargs: Any) -> np.ndarray:
        """[heading of start^-1 * rotation]."""
        start = as_quaternion(episode.start_rotation)
        here = as_quaternion(self._sim.get_agent_state().rotation)
        return np.array([_heading(start.inverse() * here)], dtype=np.float32)


class _GPS(_SimSensor):
    def __init__(self, *args: Any, sim: Any, config: ConfigView, **kwargs: Any) -> None:
        check_keys(config, ("TYPE", "DIMENSIONALITY", "UUID"))
        self._dimensionality = int(number(config, "DIMENSIONALITY", 2, 3))
        super().__init__(sim=sim, config=config)

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        return SensorTypes.POSITION


@registry.register_sensor(name="GPSSensor")
class EpisodicGPSSensor(_GPS):
    """habitat-lab's GPSSensor: the position in the start's frame ([-z, x] in 2-D)."""

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "gps"

    def get_observation(self, *args: Any, episode: Any, **kwargs: Any) -> np.ndarray:
        """Position relative to the start, float32."""
        here = self._sim.get_agent_state().position
        p = quaternion_rotate_vector(as_quaternion(episode.start_rotation).inverse(),
                                     here - np.asarray(episode.start_position, dtype=np.float32))
        if self._dimensionality == 2:
            return np.array([-p[2], p[0]], dtype=np.float32)
        return p.astype(np.float32)


@registry.register_sensor
class GlobalGPSSensor(_GPS):
    """VLN-CE's GlobalGPSSensor: the world position ([x, z] in 2-D)."""

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return "globalgps"

    def get_observation(self, *args: Any, **kwargs: Any) -> np.ndarray:
        """World position, float32."""
        p = self._sim.get_agent_state().position
        return np.array([p[0], p[2]] if self._dimensionality == 2 else p, dtype=np.float32)
