"""habitat-lab 0.1.7's core as VLN-CE runs it, over agnav: ``Env``, ``RLEnv``,
``VectorEnv``, ``Agent``, ``Measure``, ``EmbodiedTask``, ``Sensor``,
``SimulatorTaskAction``, ``registry``, ``Observations``. A harness written
for VLN-CE ports by changing its imports (docs/porting.md).

``Env(config)`` / ``RLEnv(config, dataset=None)`` read a habitat-lab task
config (``agnav.config``; ``DATASET.DATA_PATH`` is an agnav dataset
directory). ``Env(dataset_dir, split, config=dict)`` is agnav's older form:
VLN-CE's R2R task with lowercase keys (``DEFAULT_CONFIG``): 500 actions,
0.25 m steps and 15 degree turns with sliding, RGB 224x224 and depth 256x256
(HFOV 90, 1.25 m up; depth clipped to 0-10 m, normalised, HxWx1), success
within 3 m after STOP.

Actions are habitat-lab's: an index into TASK.POSSIBLE_ACTIONS (0 STOP,
1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT by default), a name, or
``{"action": name_or_index, "action_args": {...}}``; and agnav's waypoint
``{"action": "move_to", "action_args": {"theta": radians, "rho": metres}}``
(or with theta and rho beside "action"), run as the AgenticNav harness runs
it, each of its turns and steps counted as an action.

Not thread-safe: one Env per thread (VectorEnv runs several on threads).
"""
from __future__ import annotations

import logging
import random
import time
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from . import _agnav, measures, sensors  # noqa: F401 (registers the components)
from .config import ConfigError, ConfigView, node, read_task_config
from .episodes import Goal, Instruction, InstructionData, NavigationGoal, VLNEpisode  # noqa: F401
from .baselines import baseline_registry, get_env_class, make_dataset, make_env_fn  # noqa: F401
from .episodes import iterator_of, load_episodes
from .habitat import AgentState  # noqa: F401 (habitat.core.simulator's)
from .habitat_config import Config, get_config  # noqa: F401 (habitat.config.default's)
from .measures import DistanceToGoal, NDTW, SPL, Success  # noqa: F401 (habitat.tasks.nav.nav's)
from .simulator import Simulator
from .task import (Action, EmbodiedTask, Measure, Measurements, Metrics,  # noqa: F401
                   Observations, Sensor, SensorSuite, SensorTypes, SimulatorTaskAction, registry)

Dataset = _agnav.Dataset  # what an Env's episodes come from (habitat's Dataset)
Simulator = Simulator  # habitat.core.simulator's name for agnav's HabitatSim

# habitat's logger: INFO and up to stderr.
logger = logging.getLogger("agnav.vlnce")
if not logger.handlers:
    _handler = logging.StreamHandler()
    _handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s: %(message)s"))
    logger.addHandler(_handler)
    logger.setLevel(logging.INFO)

STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2, 3
ACTIONS = {"STOP": STOP, "MOVE_FORWARD": MOVE_FORWARD, "TURN_LEFT": TURN_LEFT,
           "TURN_RIGHT": TURN_RIGHT}

DEFAULT_CONFIG: Dict[str, Any] = {
    "max_episode_steps": 500,
    "success_distance": 3.0,
    "rgb": {"width": 224, "height": 224, "hfov": 90.0, "position_y": 1.25},
    "depth": {"width": 256, "height": 256, "hfov": 90.0, "position_y": 1.25,
              "min_depth": 0.0, "max_depth": 10.0, "normalize_depth": True},
}
_LEGACY_MEASURES = ["DISTANCE_TO_GOAL", "SUCCESS", "ORACLE_SUCCESS", "SPL", "NDTW", "SDTW",
                    "PATH_LENGTH", "STEPS_TAKEN", "COLLISIONS"]


class EpisodeOverError(AssertionError, RuntimeError):
    """A step before reset or after the episode ended: habitat-lab's
    AssertionError (a RuntimeError too, as agnav's older Env raised)."""


def _merged(config: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in DEFAULT_CONFIG.items()}
    for key, value in (config or {}).items():
        if key not in out:
            raise ConfigError(f"unknown config key {key!r} (known: {sorted(out)})")
        if isinstance(out[key], dict):
            unknown = set(value) - set(out[key])
            if unknown:
                raise ConfigError(f"unknown keys {sorted(unknown)} in config[{key!r}]")
            out[key].update(value)
        else:
            out[key] = value
    return out


def _camera(c: Dict[str, Any]) -> Dict[str, Any]:
    return {"WIDTH": c["width"], "HEIGHT": c["height"], "HFOV": c["hfov"],
            "POSITION": [0.0, c["position_y"], 0.0]}


def legacy_task_config(data_path: str, split: str, config: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    """The habitat-lab task config of agnav's older ``Env(dataset, split, config)``."""
    m = _merged(config)
    d, sd = m["depth"], m["success_distance"]
    return {
        "ENVIRONMENT": {"MAX_EPISODE_STEPS": m["max_episode_steps"],
                        "ITERATOR_OPTIONS": {"SHUFFLE": False, "GROUP_BY_SCENE": False,
                                             "MAX_SCENE_REPEAT_STEPS": -1}},
        "SIMULATOR": {"TURN_ANGLE": 15, "FORWARD_STEP_SIZE": 0.25,
                      "AGENT_0": {"SENSORS": ["RGB_SENSOR", "DEPTH_SENSOR"]},
                      "RGB_SENSOR": _camera(m["rgb"]),
                      "DEPTH_SENSOR": dict(_camera(d), MIN_DEPTH=d["min_depth"],
                                           MAX_DEPTH=d["max_depth"],
                                           NORMALIZE_DEPTH=d["normalize_depth"])},
        "TASK": {"TYPE": "VLN-v0", "SUCCESS_DISTANCE": sd, "SENSORS": ["INSTRUCTION_SENSOR"],
                 "MEASUREMENTS": list(_LEGACY_MEASURES), "SUCCESS": {"SUCCESS_DISTANCE": sd},
                 "ORACLE_SUCCESS": {"SUCCESS_DISTANCE": sd}, "NDTW": {"SUCCESS_DISTANCE": sd}},
        "DATASET": {"TYPE": "VLN-CE-v1", "DATA_PATH": data_path, "SPLIT": split},
    }


def _open_dataset(cfg: ConfigView, dataset: Any) -> Any:
    if dataset is not None:
        if not isinstance(dataset, _agnav.Dataset):
            raise ConfigError("dataset must be an agnav.Dataset (habitat datasets are read by "
                              "`agnav ingest`), not " + type(dataset).__name__)
        return dataset
    path = cfg.DATA_PATH
    if not isinstance(path, str) or "{" in path or path.endswith((".json", ".json.gz")):
        raise ConfigError(f"DATASET.DATA_PATH must be an agnav dataset directory (made by agnav "
                          f"ingest from the episode files), not {path!r}")
    return _agnav.Dataset(path)


def _task_config(config: Any) -> ConfigView:
    if isinstance(config, ConfigView):
        return read_task_config(config.clone(), stacklevel=5)
    if isinstance(config, dict) and "TASK_CONFIG" in config:
        config = config["TASK_CONFIG"]
    elif not isinstance(config, dict) and hasattr(config, "TASK_CONFIG"):
        config = config.TASK_CONFIG
    return read_task_config(config, stacklevel=5)


class Env:
    """habitat-lab's Env over an agnav dataset: ``Env(config)`` or
    ``Env(config=..., dataset=None)`` with a habitat-lab task config, or
    agnav's older ``Env(dataset_dir_or_Dataset, split, config=dict)``."""

    def __init__(self, dataset_or_config: Any = None, split: Optional[str] = None,
                 config: Any = None, dataset: Any = None) -> None:
        if isinstance(dataset_or_config, (str, _agnav.Dataset)) and isinstance(split, str):
            ds = dataset_or_config if isinstance(dataset_or_config, _agnav.Dataset) else None
            path = ds.path if ds else dataset_or_config
            self._config = read_task_config(legacy_task_config(path, split, config))
            dataset = ds
        else:
            given = dataset_or_config if dataset_or_config is not None else config
            if isinstance(split, _agnav.Dataset):
                dataset = split
            self._config = _task_config(given)
        self._dataset = _open_dataset(self._config.DATASET, dataset)
        self._episodes = load_episodes(self._dataset, self._config.DATASET)
        if not self._episodes:
            raise ConfigError(f"split {self._config.DATASET.SPLIT!r} of {self._dataset.path} has "
                              "no episodes (after CONTENT_SCENES, EPISODES_ALLOWED, EPISODES_TO_LOAD)")
        self._scenes = {e.scene_id: e.scene for e in self._episodes}
        self._episode_iterator = iterator_of(self._episodes, self._config.ENVIRONMENT,
                                             self._config.SEED)
        self._current_episode: Optional[VLNEpisode] = None
        self._sim = self._make_sim(self._episodes[0])
        self._task = self._make_task()
        self._max_steps = int(self._config.ENVIRONMENT.MAX_EPISODE_STEPS)
        self._max_seconds = float(self._config.ENVIRONMENT.MAX_EPISODE_SECONDS)
        self._episode_start_time: Optional[float] = None
        self._elapsed_steps = 0
        self._episode_over = False
        self.number_of_episodes = len(self._episodes)

    # --- construction -----------------------------------------------------------
    def _sim_config(self, episode: VLNEpisode) -> ConfigView:
        data = self._config.SIMULATOR.clone()
        data["SCENE"] = episode.scene_id
        agent = data[data["AGENTS"][data["DEFAULT_AGENT_ID"]]]
        agent.update(START_POSITION=list(episode.start_position),
                     START_ROTATION=list(episode.start_rotation), IS_SET_START_STATE=True)
        view = ConfigView(data, "SIMULATOR")
        object.__setattr__(view, "_agnav_dataset", self._dataset)
        object.__setattr__(view, "_agnav_scenes", self._scenes)
        return view

    def _make_sim(self, episode: VLNEpisode) -> Simulator:
        kind = registry.get_simulator(self._config.SIMULATOR.TYPE)
        if kind is None:
            raise ConfigError(f"SIMULATOR.TYPE {self._config.SIMULATOR.TYPE!r} is not registered "
                              "(register a subclass of agnav.Simulator with "
                              "registry.register_simulator)")
        return kind(self._sim_config(episode))

    def _make_task(self) -> EmbodiedTask:
        kind = registry.get_task(self._config.TASK.TYPE)
        if kind is None:
            raise ConfigError(f"TASK.TYPE {self._config.TASK.TYPE!r} is not registered "
                              "(agnav has VLN-v0 and Nav-v0)")
        return kind(config=node(self._config, "TASK"), sim=self._sim, dataset=self._dataset)

    # --- habitat-lab's properties ---------------------------------------------
    @property
    def current_episode(self) -> VLNEpisode:
        """The episode being run (AssertionError before the first reset)."""
        assert self._current_episode is not None, "call reset first"
        return self._current_episode

    @property
    def episodes(self) -> List[VLNEpisode]:
        """The episodes the Env iterates over."""
        return self._episodes

    @property
    def episode_iterator(self) -> Any:
        """habitat-lab's EpisodeIterator over the episodes."""
        return self._episode_iterator

    @property
    def sim(self) -> Simulator:
        """The simulator (agnav.Simulator, or the registered SIMULATOR.TYPE)."""
        return self._sim

    @property
    def task(self) -> EmbodiedTask:
        """The task (its measurements, sensor_suite, actions, is_stop_called)."""
        return self._task

    @property
    def episode_over(self) -> bool:
        """True after STOP or a limit; False before the first reset, as
        habitat-lab 0.1.7's (a step then raises: call reset first)."""
        return self._episode_over

    @property
    def episode_start_time(self) -> Optional[float]:
        """time.time() at the last reset."""
        return self._episode_start_time

    @property
    def action_space(self) -> Dict[str, Any]:
        """{action name: its argument space} of the task."""
        return self._task.action_space

    @property
    def observation_space(self) -> Dict[str, Any]:
        """{uuid: observation space} of the simulator's and the task's sensors."""
        spaces = dict(self._sim.sensor_suite.observation_spaces)
        spaces.update(self._task.sensor_suite.observation_spaces)
        return spaces

    # --- the episode loop -------------------------------------------------------
    def reset(self) -> Observations:
        """The next episode (habitat-lab's iterator order): the agent at its
        start; the first observations."""
        self._episode_start_time = time.time()
        self._elapsed_steps = 0
        self._episode_over = False
        self._current_episode = next(self._episode_iterator)
        self.reconfigure(self._config)
        observations = self._task.reset(episode=self._current_episode)
        self._task.measurements.reset_measures(episode=self._current_episode, task=self._task)
        self._states = [self._state(stop=False)]
        return observations

    def reconfigure(self, config: ConfigView) -> None:
        """The simulator to the current episode's scene and start."""
        self._sim.reconfigure(self._sim_config(self.current_episode))

    def step(self, action: Union[int, str, Dict[str, Any]], **kwargs: Any) -> Observations:
        """One action (see the module docstring); the observations after it."""
        if self._episode_start_time is None:
            raise EpisodeOverError("Cannot call step before calling reset")
        if self._episode_over:
            raise EpisodeOverError("Episode over, call reset before calling step")
        action = self._as_dict(action)
        if str(action["action"]).lower() == "move_to":
            return self._move_to(action)
        observations = self._task.step(action=action, episode=self._current_episode)
        self._measure(action)
        return observations

    def _as_dict(self, action: Any) -> Dict[str, Any]:
        if isinstance(action, (str, int, np.integer)) and not isinstance(action, bool):
            action = {"action": action}
        if not isinstance(action, dict) or "action" not in action:
            raise ValueError(f"an action is an index, a name or {{'action': ..., 'action_args': "
                             f"{{...}}}}, not {action!r}")
        name = action["action"]
        if isinstance(name, str) and name.lower() != "move_to" and name not in self._task.actions:
            raise ValueError(f"action {name!r} is not one of TASK.POSSIBLE_ACTIONS "
                             f"{list(self._task.actions)}")
        if isinstance(name, (int, np.integer)) and not 0 <= name < len(self._task.actions):
            raise ValueError(f"action index {name} is out of range: TASK.POSSIBLE_ACTIONS are "
                             f"{list(self._task.actions)}")
        return dict(action)

    def _measure(self, action: Dict[str, Any]) -> None:
        self._task.measurements.update_measures(episode=self._current_episode, action=action,
                                                task=self._task)
        self._elapsed_steps += 1
        self._episode_over = not self._task.is_episode_active or self._past_limit()
        self._episode_iterator.step_taken()
        stop = bool(getattr(self._task, "is_stop_called", False))
        self._states.append(self._state(stop=stop))

    def _past_limit(self) -> bool:
        if self._max_steps != 0 and self._max_steps <= self._elapsed_steps:
            return True
        return self._max_seconds != 0 and self._max_seconds <= time.time() - self._episode_start_time

    def _move_to(self, action: Dict[str, Any]) -> Observations:
        # As the harness executes it (nav/motion.h): the turn's actions, then
        # the forward steps, each an action; the episode ends at the limit.
        args = action.get("action_args") or {k: v for k, v in action.items() if k != "action"}
        if set(args) != {"theta", "rho"}:
            raise ValueError(f"move_to takes theta (radians) and rho (metres), got {sorted(args)}")
        before = self._sim._position()
        moved = self._sim.move_to(float(args["theta"]), float(args["rho"]))
        _, yaw = self._sim._native.get_agent_state()
        turns = max(0, moved["actions"] - len(moved["path"]))
        subs = [(before, False)] * turns + list(zip(moved["path"], moved["collided"]))
        for position, collided in subs:
            self._sim.set_agent_state(list(position), yaw=yaw)
            self._sim._collided = bool(collided)
            self._measure(action)
            if self._episode_over:
                break
        return self._sim.get_sensor_observations() | self._task.sensor_suite.get_observations(
            observations={}, episode=self._current_episode, action=action, task=self._task)

    def get_metrics(self) -> Metrics:
        """The measures of TASK.MEASUREMENTS, by uuid."""
        if self._current_episode is None:
            raise EpisodeOverError("call reset first")
        return self._task.measurements.get_metrics()

    def _state(self, stop: bool) -> Dict[str, Any]:
        position, yaw = self._sim._native.get_agent_state()
        return {"position": list(position), "heading": float(yaw), "stop": stop}

    def trajectory(self) -> List[Dict[str, Any]]:
        """The episode in VLN-CE's inference format (the start, then a state per
        action): what ``agnav import trajectories`` reads."""
        return [dict(s) for s in self._states]

    def seed(self, seed: int) -> None:
        """habitat-lab's: seeds random, numpy, the simulator and the task."""
        random.seed(seed)
        np.random.seed(seed)
        self._sim.seed(seed)
        self._task.seed(seed)

    def render(self, mode: str = "rgb") -> np.ndarray:
        """The observation of sensor ``mode``."""
        return self._sim.render(mode)

    def close(self) -> None:
        """Closes the simulator."""
        self._sim.close()

    def __enter__(self) -> "Env":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class RLEnv:
    """habitat-lab's RLEnv: wraps an Env; subclasses give get_reward_range,
    get_reward, get_done and get_info; step returns (obs, reward, done, info)."""

    def __init__(self, config: Any, dataset: Any = None) -> None:
        self._env = Env(config=config, dataset=dataset)
        self.observation_space = self._env.observation_space
        self.action_space = self._env.action_space
        self.number_of_episodes = self._env.number_of_episodes
        self.reward_range = self.get_reward_range()

    @property
    def habitat_env(self) -> Env:
        """The wrapped Env."""
        return self._env

    @property
    def episodes(self) -> List[VLNEpisode]:
        """The Env's episodes."""
        return self._env.episodes

    @property
    def current_episode(self) -> VLNEpisode:
        """The Env's current episode."""
        return self._env.current_episode

    def reset(self) -> Observations:
        """The Env's reset."""
        return self._env.reset()

    def get_reward_range(self) -> Any:
        """[min, max] of the reward (the subclass's)."""
        raise NotImplementedError

    def get_reward(self, observations: Observations) -> Any:
        """The reward after a step (the subclass's)."""
        raise NotImplementedError

    def get_done(self, observations: Observations) -> bool:
        """Whether the episode is done (the subclass's)."""
        raise NotImplementedError

    def get_info(self, observations: Observations) -> Dict[Any, Any]:
        """Information after a step (the subclass's)."""
        raise NotImplementedError

    def step(self, *args: Any, **kwargs: Any) -> Tuple[Observations, Any, bool, dict]:
        """The Env's step, then (observations, reward, done, info)."""
        observations = self._env.step(*args, **kwargs)
        return (observations, self.get_reward(observations), self.get_done(observations),
                self.get_info(observations))

    def seed(self, seed: Optional[int] = None) -> None:
        """The Env's seed."""
        self._env.seed(seed)

    def render(self, mode: str = "rgb") -> np.ndarray:
        """The Env's render."""
        return self._env.render(mode)

    def close(self) -> None:
        """Closes the Env."""
        self._env.close()

    def __enter__(self) -> "RLEnv":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class Agent:
    """habitat-lab's Agent: ``reset()`` before an episode, ``act(observations)``
    -> an action for Env.step."""

    def reset(self) -> None:
        """Called before each episode."""
        raise NotImplementedError

    def act(self, observations: Observations) -> Union[int, str, Dict[str, Any]]:
        """The next action."""
        raise NotImplementedError


def __getattr__(name: str) -> Any:
    # VectorEnv lives in its own module (threads); imported on first use.
    if name in ("VectorEnv", "ThreadedVectorEnv"):
        from .vector_env import VectorEnv
        return VectorEnv
    raise AttributeError(f"module 'agnav.vlnce' has no attribute {name!r}")


__all__ = ["Agent", "AgentState", "Config", "Dataset", "DistanceToGoal", "EmbodiedTask", "Env",
           "Measure", "Observations", "RLEnv", "Sensor", "SensorSuite", "SensorTypes", "Simulator",
           "SimulatorTaskAction", "Success", "VectorEnv", "baseline_registry", "get_config",
           "get_env_class", "logger", "make_dataset", "make_env_fn", "registry"]
