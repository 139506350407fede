"""habitat-lab 0.1.7's task core over agnav: ``registry``, ``Measure``,
``Sensor``, ``SimulatorTaskAction``, ``EmbodiedTask``, ``Observations``, with
habitat-lab's call order. A harness's own measure, sensor or task action is
registered as in habitat-lab (``@registry.register_measure``) and named by its
``TYPE`` in the task config; its config node is handed to it as ``config``.

A task action counts as one step of the episode whatever it does inside (as
in habitat-lab: Open-Nav's HIGHTOLOW walks many forward steps in one).
"""
from __future__ import annotations

import enum
from collections import OrderedDict
from typing import Any, Callable, Dict, Iterable, List, Optional, Type

import numpy as np

from .actions import HabitatSimActions


class SensorTypes(enum.Enum):
    """habitat-lab's enumeration of sensor kinds."""

    NULL = 0
    COLOR = 1
    DEPTH = 2
    NORMAL = 3
    SEMANTIC = 4
    PATH = 5
    POSITION = 6
    FORCE = 7
    TENSOR = 8
    TEXT = 9
    MEASUREMENT = 10
    HEADING = 11
    TACTILE = 12
    TOKEN_IDS = 13


class Sensor:
    """habitat-lab's Sensor: subclasses give ``_get_uuid``,
    ``_get_sensor_type``, ``_get_observation_space`` and ``get_observation``.
    A config with ``UUID`` overrides the uuid, as in habitat-lab."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.config = kwargs.get("config")
        if self.config is not None and hasattr(self.config, "UUID"):
            self.uuid = self.config.UUID
        else:
            self.uuid = self._get_uuid(*args, **kwargs)
        self.sensor_type = self._get_sensor_type(*args, **kwargs)
        self.observation_space = self._get_observation_space(*args, **kwargs)

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        raise NotImplementedError

    def _get_sensor_type(self, *args: Any, **kwargs: Any) -> SensorTypes:
        raise NotImplementedError

    def _get_observation_space(self, *args: Any, **kwargs: Any) -> Any:
        return None  # agnav has no gym: spaces are the sensor's own business

    def get_observation(self, *args: Any, **kwargs: Any) -> Any:
        """The sensor's current observation."""
        raise NotImplementedError


class Observations(dict):
    """habitat-lab's Observations: {uuid: each sensor's get_observation(...)}."""

    def __init__(self, sensors: Dict[str, Sensor], *args: Any, **kwargs: Any) -> None:
        super().__init__((uuid, s.get_observation(*args, **kwargs)) for uuid, s in sensors.items())


class SensorSuite:
    """habitat-lab's SensorSuite: sensors by uuid (AssertionError on a duplicate)."""

    def __init__(self, sensors: Iterable[Sensor]) -> None:
        self.sensors: Dict[str, Sensor] = OrderedDict()
        for sensor in sensors:
            assert sensor.uuid not in self.sensors, f"'{sensor.uuid}' is duplicated sensor uuid"
            self.sensors[sensor.uuid] = sensor
        self.observation_spaces = {u: s.observation_space for u, s in self.sensors.items()}

    def get(self, uuid: str) -> Sensor:
        """The sensor of that uuid (KeyError when none)."""
        return self.sensors[uuid]

    def get_observations(self, *args: Any, **kwargs: Any) -> Observations:
        """Every sensor's observation, passing the arguments on."""
        return Observations(self.sensors, *args, **kwargs)


class Measure:
    """habitat-lab's Measure: subclasses give ``_get_uuid``, ``reset_metric``
    (called at each reset) and ``update_metric`` (after each step), and keep
    the value in ``_metric``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.uuid = self._get_uuid(*args, **kwargs)
        self._metric = None

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        raise NotImplementedError

    def reset_metric(self, *args: Any, **kwargs: Any) -> None:
        """Resets the metric for a new episode."""
        raise NotImplementedError

    def update_metric(self, *args: Any, **kwargs: Any) -> None:
        """Updates the metric after a step."""
        raise NotImplementedError

    def get_metric(self) -> Any:
        """The current value."""
        return self._metric


class Metrics(dict):
    """habitat-lab's Metrics: {uuid: measure.get_metric()}."""

    def __init__(self, measures: Dict[str, Measure]) -> None:
        super().__init__((uuid, m.get_metric()) for uuid, m in measures.items())


class Measurements:
    """habitat-lab's Measurements: measures by uuid, reset and updated in order."""

    def __init__(self, measures: Iterable[Measure]) -> None:
        self.measures: Dict[str, Measure] = OrderedDict()
        for measure in measures:
            assert measure.uuid not in self.measures, f"'{measure.uuid}' is duplicated measure uuid"
            self.measures[measure.uuid] = measure

    def reset_measures(self, *args: Any, **kwargs: Any) -> None:
        """reset_metric of every measure."""
        for measure in self.measures.values():
            measure.reset_metric(*args, **kwargs)

    def update_measures(self, *args: Any, **kwargs: Any) -> None:
        """update_metric of every measure."""
        for measure in self.measures.values():
            measure.update_metric(*args, **kwargs)

    def get_metrics(self) -> Metrics:
        """Every measure's current value."""
        return Metrics(self.measures)

    def check_measure_dependencies(self, measure_name: str, dependencies: List[str]) -> None:
        """AssertionError unless every dependency is listed before ``measure_name``."""
        order = list(self.measures)
        for dep in dependencies:
            assert dep in self.measures, (f"{measure_name} measure requires {dep} listed in the "
                                          "measures list in the config.")
            assert order.index(measure_name) > order.index(dep), (
                f"{measure_name} measure requires be listed after {dep} in the measures list")


class Action:
    """habitat-lab's task Action: ``reset`` at each episode, ``step(**action_args,
    task=...)`` returns observations."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        return

    def reset(self, *args: Any, **kwargs: Any) -> None:
        """Resets the action's state for a new episode."""
        raise NotImplementedError

    def step(self, *args: Any, **kwargs: Any) -> Any:
        """Runs the action; returns the simulator's observations."""
        raise NotImplementedError

    @property
    def action_space(self) -> Any:
        """The action's argument space (None: agnav has no gym)."""
        return None


class SimulatorTaskAction(Action):
    """habitat-lab's SimulatorTaskAction: ``self._sim`` and ``self._config``."""

    def __init__(self, *args: Any, config: Any, sim: Any, **kwargs: Any) -> None:
        self._config = config
        self._sim = sim

    def reset(self, *args: Any, **kwargs: Any) -> None:
        """Nothing to reset."""
        return None

    def step(self, *args: Any, **kwargs: Any) -> Any:
        """Runs the action; returns the simulator's observations."""
        raise NotImplementedError


class Registry:
    """habitat-lab's registry: classes by kind and name (the class name unless
    ``name=`` is given), for the task config's TYPE keys."""

    def __init__(self) -> None:
        self.mapping: Dict[str, Dict[str, Any]] = {k: {} for k in (
            "task", "task_action", "sim", "sensor", "measure", "dataset", "action_space_config")}

    def _register(self, kind: str, to_register: Optional[type], name: Optional[str],
                  base: Optional[Callable[[], type]]) -> Any:
        def wrap(cls: type) -> type:
            want = base() if base else None
            assert want is None or issubclass(cls, want), f"{cls} must be a subclass of {want}"
            self.mapping[kind][cls.__name__ if name is None else name] = cls
            return cls
        return wrap if to_register is None else wrap(to_register)

    def register_task(self, to_register: Optional[type] = None, *, name: Optional[str] = None) -> Any:
        """Registers an EmbodiedTask subclass (decorator, with or without name=)."""
        return self._register("task", to_register, name, lambda: EmbodiedTask)

    def register_task_action(self, to_register: Optional[type] = None, *,
                             name: Optional[str] = None) -> Any:
        """Registers a task Action subclass."""
        return self._register("task_action", to_register, name, lambda: Action)

    def register_simulator(self, to_register: Optional[type] = None, *,
                           name: Optional[str] = None) -> Any:
        """Registers a simulator: a subclass of agnav's HabitatSim (agnav.Simulator)."""
        from .simulator import Simulator
        return self._register("sim", to_register, name, lambda: Simulator)

    def register_sensor(self, to_register: Optional[type] = None, *, name: Optional[str] = None) -> Any:
        """Registers a Sensor subclass."""
        return self._register("sensor", to_register, name, lambda: Sensor)

    def register_measure(self, to_register: Optional[type] = None, *,
                         name: Optional[str] = None) -> Any:
        """Registers a Measure subclass."""
        return self._register("measure", to_register, name, lambda: Measure)

    def register_dataset(self, to_register: Optional[type] = None, *,
                         name: Optional[str] = None) -> Any:
        """Accepted for imports' sake; agnav's episodes come from its dataset."""
        return self._register("dataset", to_register, name, None)

    def register_action_space_configuration(self, to_register: Optional[type] = None, *,
                                            name: Optional[str] = None) -> Any:
        """Accepted for imports' sake; agnav has the v0 and v1 action spaces."""
        return self._register("action_space_config", to_register, name, None)

    def get_task(self, name: str) -> Optional[Type["EmbodiedTask"]]:
        """The task registered as ``name`` (None when none)."""
        return self.mapping["task"].get(name)

    def get_task_action(self, name: str) -> Optional[type]:
        """The task action registered as ``name``."""
        return self.mapping["task_action"].get(name)

    def get_simulator(self, name: str) -> Optional[type]:
        """The simulator registered as ``name``."""
        return self.mapping["sim"].get(name)

    def get_sensor(self, name: str) -> Optional[type]:
        """The sensor registered as ``name``."""
        return self.mapping["sensor"].get(name)

    def get_measure(self, name: str) -> Optional[type]:
        """The measure registered as ``name``."""
        return self.mapping["measure"].get(name)


registry = Registry()


class EmbodiedTask:
    """habitat-lab's EmbodiedTask: measures (TASK.MEASUREMENTS), task sensors
    (TASK.SENSORS) and actions (TASK.POSSIBLE_ACTIONS, each from
    TASK.ACTIONS.<NAME>.TYPE), made from the registry in the config's order."""

    def __init__(self, config: Any, sim: Any, dataset: Any = None) -> None:
        self._config = config
        self._sim = sim
        self._dataset = dataset
        self._is_episode_active = False
        self.measurements = Measurements(
            self._init_entities(config.MEASUREMENTS, registry.get_measure, config).values())
        self.sensor_suite = SensorSuite(
            self._init_entities(config.SENSORS, registry.get_sensor, config).values())
        self.actions = self._init_entities(config.POSSIBLE_ACTIONS, registry.get_task_action,
                                           config.ACTIONS)
        self._action_keys = list(self.actions)

    def _init_entities(self, entity_names: List[str], get: Callable[[str], Optional[type]],
                       entities_config: Any) -> "OrderedDict[str, Any]":
        from .config import ConfigError
        entities: "OrderedDict[str, Any]" = OrderedDict()
        for name in entity_names:
            if name not in entities_config:
                raise ConfigError(f"{entities_config.path} has no node {name} (it is listed)")
            cfg = entities_config[name]
            kind = get(cfg.get("TYPE", ""))
            if kind is None:
                raise ConfigError(f"{cfg.path}.TYPE {cfg.get('TYPE')!r} is not registered (a "
                                  "harness registers its own with agnav.vlnce.registry)")
            entities[name] = kind(sim=self._sim, config=cfg, dataset=self._dataset, task=self)
        return entities

    def reset(self, episode: Any) -> Observations:
        """The simulator's reset observations plus the task sensors'."""
        observations = self._sim.reset()
        observations.update(self.sensor_suite.get_observations(
            observations=observations, episode=episode, task=self))
        for action in self.actions.values():
            action.reset(episode=episode, task=self)
        self._is_episode_active = True
        return observations

    def step(self, action: Dict[str, Any], episode: Any) -> Observations:
        """Runs ``action`` {"action": name or index, "action_args": {...}}."""
        if action.get("action_args") is None:
            action["action_args"] = {}
        name = action["action"]
        if isinstance(name, (int, np.integer)) and not isinstance(name, bool):
            name = self.get_action_name(int(name))
        assert name in self.actions, f"Can't find '{name}' action in {list(self.actions)}."
        observations = self.actions[name].step(**action["action_args"], task=self)
        observations.update(self.sensor_suite.get_observations(
            observations=observations, episode=episode, action=action, task=self))
        self._is_episode_active = self._check_episode_is_active(
            observations=observations, action=action, episode=episode)
        return observations

    def get_action_name(self, action_index: int) -> str:
        """The name of the action at that index of POSSIBLE_ACTIONS."""
        if not 0 <= action_index < len(self.actions):
            raise ValueError(f"Action index '{action_index}' is out of range.")
        return self._action_keys[action_index]

    @property
    def action_space(self) -> Dict[str, Any]:
        """{action name: its argument space}."""
        return {name: a.action_space for name, a in self.actions.items()}

    def overwrite_sim_config(self, sim_config: Any, episode: Any) -> Any:
        """The simulator config for the episode (agnav's simulator takes the
        episode's scene and start from the Env directly)."""
        return sim_config

    def _check_episode_is_active(self, *args: Any, **kwargs: Any) -> bool:
        return not getattr(self, "is_stop_called", False)

    @property
    def is_episode_active(self) -> bool:
        """False once the task has ended the episode (STOP)."""
        return self._is_episode_active

    def seed(self, seed: int) -> None:
        """Nothing random in the task."""
        return


@registry.register_task(name="VLN-v0")
class VLNTask(EmbodiedTask):
    """VLN-CE's task (habitat-lab's VLN-v0, which is Nav-v0's): the episode
    ends on STOP or the Env's step limit."""


registry.register_task(VLNTask, name="Nav-v0")


def _sim_step(action_id: int) -> Callable[..., Any]:
    def step(self: SimulatorTaskAction, *args: Any, **kwargs: Any) -> Any:
        return self._sim.step(action_id)
    step.__doc__ = "sim.step of the action's id; returns the observations."
    return step


@registry.register_task_action
class StopAction(SimulatorTaskAction):
    """habitat-lab's StopAction: sets ``task.is_stop_called``."""

    name: str = "STOP"

    def reset(self, task: EmbodiedTask, *args: Any, **kwargs: Any) -> None:
        """is_stop_called = False."""
        task.is_stop_called = False  # type: ignore[attr-defined]

    def step(self, task: EmbodiedTask, *args: Any, **kwargs: Any) -> Any:
        """is_stop_called = True; the observations where the agent stands."""
        task.is_stop_called = True  # type: ignore[attr-defined]
        return self._sim.get_observations_at()


for _name, _id in (("MoveForwardAction", "MOVE_FORWARD"), ("TurnLeftAction", "TURN_LEFT"),
                   ("TurnRightAction", "TURN_RIGHT"), ("LookUpAction", "LOOK_UP"),
                   ("LookDownAction", "LOOK_DOWN")):
    registry.register_task_action(type(_name, (SimulatorTaskAction,), {
        "__doc__": f"habitat-lab's {_name}: sim.step(HabitatSimActions.{_id}).",
        "step": _sim_step(getattr(HabitatSimActions, _id))}))


@registry.register_task_action
class TeleportAction(SimulatorTaskAction):
    """habitat-lab's TeleportAction: to (position, rotation) when navigable."""

    def step(self, *args: Any, position: List[float], rotation: Any, **kwargs: Any) -> Any:
        """Moves the agent there if navigable; the observations where it stands."""
        if not self._sim.is_navigable(position):
            return self._sim.get_observations_at()
        return self._sim.get_observations_at(position=position, rotation=rotation,
                                             keep_agent_at_new_pose=True)
