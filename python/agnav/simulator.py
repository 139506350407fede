"""agnav.Simulator: one loaded scene, with agnav's own calls (the rig's
``get_observations()``, ``move_to``, the tools) and habitat-lab 0.1.7's
``HabitatSim`` calls, which the harnesses make through ``env.sim``:

``step(action_id)`` -> observations, ``step_without_obs``,
``previous_step_collided``, ``get_observations_at(position, rotation,
keep_agent_at_new_pose)``, ``get_agent_state(0)``, ``set_agent_state(position,
rotation, reset_sensors=...)`` -> True, ``geodesic_distance(a, b_or_list,
episode)``, ``get_straight_shortest_path_points``, ``is_navigable``,
``forward_vector``, ``up_vector``, ``get_agent(0).agent_config.action_space``,
``habitat_config``, ``sensor_suite``, ``reset``, ``reconfigure``.

Made as ``Simulator(dataset, scene_id, views=4, ...)`` it observes agnav's
rig (view k at 360 k / N degrees to the left); made from a habitat-lab
``SIMULATOR`` config (as ``agnav.vlnce.Env`` makes it, or a registered
subclass of it) it observes the config's named sensors. A step of a
lowercase name (``step("move_forward")``) is agnav's older call and returns
whether it collided; a step of a habitat action id or name returns the
observations, as habitat-lab's.

Safe from several threads: the native calls are serialised by the scene's
lock; the Python state (previous collision, action amounts) is one
simulator's, so a simulator belongs to one Env.
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _agnav
from .actions import AgentConfiguration, HabitatSimActions, action_space_v0, action_space_v1
from .config import DEFAULTS, ConfigError, ConfigView, names, number
from .habitat import AgentState, PathFinder, ShortestPath, Vector
from .rotations import RotationLike, yaw_of, yaw_quaternion
from .sensors import VisualSensor
from .task import SensorSuite, registry

_LEGACY_STEPS = ("move_forward", "turn_left", "turn_right", "stop")


class _Agent:
    """habitat-sim's Agent, as far as harnesses reach into it: ``agent_config``
    (``action_space``, ``height``, ``radius``), ``get_state()``, ``set_state()``."""

    def __init__(self, sim: "Simulator", agent_config: AgentConfiguration) -> None:
        self._sim = sim
        self.agent_config = agent_config

    def get_state(self) -> AgentState:
        """The agent's state."""
        return self._sim.get_agent_state()

    def set_state(self, state: AgentState, reset_sensors: bool = True) -> None:
        """Places the agent at ``state``."""
        self._sim.set_agent_state(state.position, state.rotation, reset_sensors=reset_sensors)


def _legacy_config() -> ConfigView:
    # agnav's own rig: VLN-CE's motion (0.25 m, 15 degrees).
    sim = dict(DEFAULTS["SIMULATOR"], TURN_ANGLE=15)
    return ConfigView(sim, "SIMULATOR")


class Simulator:
    """One loaded scene: agnav's rig and tools, and habitat-lab's HabitatSim
    (see the module docstring). ``Simulator(dataset, scene_id, views=4,
    width=512, height=512, hfov_deg=90, camera_height_m=1.25, headlight=False,
    max_depth_m=10, threads=0)``, or ``Simulator(config)`` with a habitat-lab
    SIMULATOR config that the Env made (it carries the dataset)."""

    def __init__(self, dataset: Any, scene_id: Optional[str] = None, views: int = 4,
                 width: int = 512, height: int = 512, hfov_deg: float = 90.0,
                 camera_height_m: float = 1.25, headlight: bool = False,
                 max_depth_m: float = 10.0, threads: int = 0) -> None:
        self._collided = False
        self._sensors: Optional[SensorSuite] = None
        if isinstance(dataset, ConfigView):
            self._init_from_config(dataset, threads=1)
            return
        if scene_id is None:
            raise TypeError("Simulator(dataset, scene_id, ...) or Simulator(config)")
        self._dataset = dataset
        self._native = _agnav.Simulator(dataset, scene_id, views, width, height, hfov_deg,
                                        camera_height_m, headlight, max_depth_m, threads)
        self.habitat_config = _legacy_config()
        self._agent = _Agent(self, AgentConfiguration(1.5, 0.1, action_space_v0(0.25, 15)))

    # --- made from a habitat-lab config -------------------------------------
    def _init_from_config(self, config: ConfigView, threads: int) -> None:
        self._dataset = getattr(config, "_agnav_dataset", None)
        self._scenes: Dict[str, str] = getattr(config, "_agnav_scenes", {})
        if self._dataset is None:
            raise ConfigError("a Simulator made from a habitat config needs the agnav dataset: "
                              "make it through agnav.vlnce.Env (which passes it on)")
        self.habitat_config = config
        self._sensors = self._make_sensors(config)
        self._current_scene = config.SCENE
        self._native = self._load(config.SCENE)
        self._agent = _Agent(self, self._agent_config(config))

    def _make_sensors(self, config: ConfigView) -> SensorSuite:
        agent = config[config.AGENTS[config.DEFAULT_AGENT_ID]]
        sensors = []
        for name in names(agent, "SENSORS"):
            if name not in config:
                raise ConfigError(f"{agent.path}.SENSORS names {name}, but {config.path}.{name} "
                                  "is not defined")
            kind = registry.get_sensor(config[name].get("TYPE", ""))
            if kind is None or not issubclass(kind, VisualSensor):
                raise ConfigError(f"{config.path}.{name}.TYPE {config[name].get('TYPE')!r} is not "
                                  "a simulator sensor agnav renders (HabitatSimRGBSensor, "
                                  "HabitatSimDepthSensor)")
            sensors.append(kind(config=config[name]))
        return SensorSuite(sensors)

    def _agent_config(self, config: ConfigView) -> AgentConfiguration:
        forward = number(config, "FORWARD_STEP_SIZE", 0, 100)
        turn = number(config, "TURN_ANGLE", 0, 360)
        if config.ACTION_SPACE_CONFIG == "v1":
            space = action_space_v1(forward, turn, number(config, "TILT_ANGLE", 0, 90))
        else:
            space = action_space_v0(forward, turn)
        agent = config[config.AGENTS[config.DEFAULT_AGENT_ID]]
        return AgentConfiguration(agent.HEIGHT, agent.RADIUS, space)

    def _load(self, scene_path: str) -> Any:
        scene = self._scenes.get(scene_path)
        if scene is None:
            raise ConfigError(f"SIMULATOR.SCENE {scene_path!r} is not a scene of the dataset "
                              f"{self._dataset.path}")
        depths = [s.max_depth for s in self._sensors.sensors.values() if hasattr(s, "max_depth")]
        return _agnav.Simulator(self._dataset, scene, 1, 64, 64, 90.0, 1.25, False,
                                max(depths + [10.0]), 1)

    def reconfigure(self, config: ConfigView) -> None:
        """habitat-lab's: loads config.SCENE when it differs from the loaded one
        (keeping the agent state otherwise) and sets the start state."""
        if self._sensors is None:
            raise RuntimeError("reconfigure is for a Simulator made from a habitat config")
        self.habitat_config = config
        if config.SCENE != self._current_scene:
            # A new scene: a new agent (habitat-sim keeps the agent, and the
            # action amounts a harness changed, within a scene).
            self._native = self._load(config.SCENE)
            self._current_scene = config.SCENE
            self._agent = _Agent(self, self._agent_config(config))
        self._update_agent_state()

    def _update_agent_state(self) -> bool:
        agent = self.habitat_config[self.habitat_config.AGENTS[0]]
        if not agent.IS_SET_START_STATE:
            return False
        self.set_agent_state(agent.START_POSITION, agent.START_ROTATION)
        return True

    def reset(self) -> Dict[str, Any]:
        """habitat-lab's: the agent to its start state (when the config sets
        one); the observations there."""
        if self._sensors is not None:
            self._update_agent_state()
        self._collided = False
        return self.get_sensor_observations()

    # --- state ------------------------------------------------------------------
    def get_agent(self, agent_id: int = 0) -> _Agent:
        """habitat-sim's agent 0 (its agent_config.action_space amounts are live)."""
        assert agent_id == 0, "agnav has one agent"
        return self._agent

    def get_agent_state(self, agent_id: int = 0) -> AgentState:
        """habitat-lab's agent state: float32 position and a quaternion rotation
        (np.quaternion with numpy-quaternion, else agnav.rotations.Quaternion)."""
        assert agent_id == 0, "No support of multi agent in agnav yet."
        position, yaw = self._native.get_agent_state()
        return AgentState(position, yaw_quaternion(yaw))

    def set_agent_state(self, position: Vector, rotation: Optional[Union[RotationLike, float]] = None,
                        agent_id: int = 0, reset_sensors: bool = True, *,
                        yaw: Optional[float] = None) -> bool:
        """Places the agent, as habitat-lab's (returns True): rotation a
        quaternion (either type) or [x, y, z, w] coefficients, about +Y only;
        or yaw= radians about +Y (positive left); or a number as yaw (agnav's
        older (position, yaw)). Not snapped."""
        assert agent_id == 0, "agnav has one agent"
        if isinstance(rotation, (int, float, np.floating)) and yaw is None:
            rotation, yaw = None, float(rotation)
        if rotation is not None and yaw is not None:
            raise ValueError("give yaw or rotation, not both")
        if rotation is not None:
            yaw = yaw_of(rotation)
        if yaw is None:
            raise ValueError("give yaw (radians) or rotation [x, y, z, w]")
        self._native.set_agent_state(np.asarray(position, dtype=np.float64).tolist(), yaw=yaw)
        return True

    def _yaw(self) -> float:
        return float(self._native.get_agent_state()[1])

    def _position(self) -> List[float]:
        return list(self._native.get_agent_state()[0])

    # --- actions ----------------------------------------------------------------
    def step(self, action: Union[int, str]) -> Any:
        """habitat-lab's step: an action id (HabitatSimActions) or its name
        -> the observations after it. agnav's older lowercase names
        (move_forward, turn_left, turn_right, stop) -> whether it collided."""
        if isinstance(action, str) and action in _LEGACY_STEPS:
            return self._native.step(action)
        self._act(action)
        return self.get_sensor_observations()

    def step_without_obs(self, action: Union[int, str]) -> None:
        """The action, with no render (Open-Nav's Sim-v1 call)."""
        self._act(action)

    def _act(self, action: Union[int, str]) -> None:
        if isinstance(action, str) and not HabitatSimActions.has_action(action):
            raise ValueError(f"action must be a HabitatSimActions id or name ({', '.join(HabitatSimActions)}) "
                             f"or move_forward, turn_left, turn_right, stop, not {action!r}")
        key = HabitatSimActions[action] if isinstance(action, str) else action
        space = self._agent.agent_config.action_space
        if key not in space:
            raise KeyError(f"action {action!r} is not in the agent's action space "
                           f"{sorted(space)}")
        spec = space[key]
        self._collided = False
        if spec.name == "move_forward":
            self._collided = self._native._step_forward(float(spec.actuation.amount))
        elif spec.name in ("turn_left", "turn_right"):
            sign = 1 if spec.name == "turn_left" else -1
            self.set_agent_state(self._position(),
                                 yaw=self._yaw() + sign * math.radians(spec.actuation.amount))
        elif spec.name in ("look_up", "look_down"):
            raise NotImplementedError(f"{spec.name}: agnav renders level cameras (no tilt)")
        elif spec.name != "stop":
            raise NotImplementedError(f"agnav's agent has no action {spec.name!r}")

    @property
    def previous_step_collided(self) -> bool:
        """Whether the last step's forward move was shortened by a wall
        (False after reset and get_observations_at, as habitat's)."""
        return self._collided

    def move_to(self, theta: float, rho: float) -> Dict[str, Any]:
        """agnav's move_to as the harness executes it: turn by theta radians in
        15 degree actions, then floor(rho / 0.25) forward steps. Returns
        {path, collided, collisions, actions}."""
        return self._native.move_to(theta, rho)

    # --- observations ---------------------------------------------------------
    @property
    def sensor_suite(self) -> Optional[SensorSuite]:
        """The config's simulator sensors (None for a rig simulator)."""
        return self._sensors

    def get_observations(self) -> Dict[str, np.ndarray]:
        """agnav's rig: {'rgb_k': HxWx3 uint8, 'depth_k': HxW float32 metres}."""
        return self._native.get_observations()

    def get_sensor_observations(self) -> Dict[str, Any]:
        """The sensors' observations at the agent's pose (the rig's for a rig
        simulator); each distinct camera is rendered once, GIL released."""
        if self._sensors is None:
            return self._native.get_observations()
        renders: Dict[Tuple[Any, ...], Dict[str, np.ndarray]] = {}
        sim_obs, used = {}, set()
        for uuid, sensor in self._sensors.sensors.items():
            g = sensor.geometry  # (width, height, hfov, up, yaw, right, back): _view's arguments
            if g not in renders:
                renders[g] = self._native._view(*g)
            kind = "depth_0" if sensor.sim_sensor_type == "DEPTH" else "rgb_0"
            # A sensor may change its array in place (depth's clip): one each.
            sim_obs[uuid] = renders[g][kind].copy() if (g, kind) in used else renders[g][kind]
            used.add((g, kind))
        return self._sensors.get_observations(sim_obs)

    def get_observations_at(self, position: Optional[Vector] = None,
                            rotation: Optional[RotationLike] = None,
                            keep_agent_at_new_pose: bool = False) -> Dict[str, Any]:
        """The observations at (position, rotation) (where the agent is when
        either is None); the agent goes back unless keep_agent_at_new_pose."""
        before = self._native.get_agent_state()
        if position is not None and rotation is not None:
            self.set_agent_state(position, rotation, reset_sensors=False)
        self._collided = False
        observations = self.get_sensor_observations()
        if not keep_agent_at_new_pose:
            self._native.set_agent_state(list(before[0]), yaw=before[1])
        return observations

    def render(self, mode: str = "rgb") -> np.ndarray:
        """The observation of sensor ``mode`` (its uuid)."""
        obs = self.get_sensor_observations()
        assert mode in obs, f"mode {mode} sensor is not active"
        return obs[mode]

    # --- navigation -------------------------------------------------------------
    @property
    def pathfinder(self) -> PathFinder:
        """habitat-sim's PathFinder over this scene's navmesh."""
        return PathFinder(self._native.pathfinder)

    @property
    def scene_id(self) -> str:
        """The loaded scene's agnav id."""
        return self._native.scene_id

    def geodesic_distance(self, position_a: Vector,
                          position_b: Union[Vector, Sequence[Vector]],
                          episode: Optional[Any] = None) -> float:
        """Geodesic metres from a to b, or to the nearest of a list of points
        (inf when none is reachable); ``episode`` is accepted (habitat caches
        the path on it; agnav needs no cache)."""
        return self.pathfinder.geodesic_distance(position_a, position_b)

    def get_straight_shortest_path_points(self, position_a: Vector,
                                          position_b: Vector) -> List[np.ndarray]:
        """The shortest path's corner points from a to b (float32; [] when none)."""
        path = ShortestPath()
        path.requested_start = np.asarray(position_a, dtype=np.float32)
        path.requested_end = np.asarray(position_b, dtype=np.float32)
        self.pathfinder.find_path(path)
        return path.points

    def is_navigable(self, point: Vector) -> bool:
        """Whether the agent can stand at ``point``."""
        return self.pathfinder.is_navigable(point)

    def sample_navigable_point(self) -> List[float]:
        """A random navigable point (seeded by seed())."""
        return self.pathfinder.get_random_navigable_point().tolist()

    def distance_to_closest_obstacle(self, position: Vector, max_search_radius: float = 2.0) -> float:
        """Metres to the navmesh boundary, searched within max_search_radius."""
        return self.pathfinder.distance_to_closest_obstacle(position, max_search_radius)

    def island_radius(self, position: Vector) -> float:
        """The radius of the point's navmesh island."""
        return self.pathfinder.island_radius(position)

    @property
    def up_vector(self) -> np.ndarray:
        """+Y."""
        return np.array([0.0, 1.0, 0.0])

    @property
    def forward_vector(self) -> np.ndarray:
        """-Z: the forward direction of an agent at yaw 0."""
        return -np.array([0.0, 0.0, 1.0])

    def seed(self, seed: int) -> None:
        """Seeds the navmesh's random points."""
        self.pathfinder.seed(seed)

    def close(self) -> None:
        """Nothing to release before the simulator is dropped."""

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # --- agnav's tools -----------------------------------------------------------
    def query_depth(self, obs: Dict[str, np.ndarray], view: int, u: float, v: float) -> Dict[str, Any]:
        """The query_depth tool at (u, v) of a rig view (see agnav._agnav)."""
        return self._native.query_depth(obs, view, u, v)

    def plan_move(self, obs: Dict[str, np.ndarray], view: int, u: float, v: float) -> Dict[str, Any]:
        """What move_to would do with that pixel: {execute, theta, rho, reason}."""
        return self._native.plan_move(obs, view, u, v)

    def _view(self, width: int, height: int, hfov_deg: float, camera_height_m: float,
              yaw_offset: float = 0.0, right_m: float = 0.0, back_m: float = 0.0) -> Dict[str, Any]:
        return self._native._view(width, height, hfov_deg, camera_height_m, yaw_offset, right_m,
                                  back_m)

    def _render_seconds(self, n: int, *args: Any) -> float:
        return self._native._render_seconds(n, *args)


registry.register_simulator(Simulator, name="Sim-v0")
