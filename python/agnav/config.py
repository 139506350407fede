"""habitat-lab task configs, as VLN-CE's ``vlnce_task.yaml`` names them, read
from any object with attribute or item access: a yacs ``CfgNode`` (habitat's
``Config``), a ``SimpleNamespace``, a dict, or nestings of them.

The keys are habitat-lab 0.1.7's defaults plus VLN-CE's extension of them
(``habitat_extensions/config/default.py``). Each is one of:

- honoured (it means here what it means in habitat-lab);
- accepted and named once in a warning, when it means nothing here and is
  set to other than habitat-lab's default (``DATASET.SCENES_DIR``,
  ``SIMULATOR.HABITAT_SIM_V0.GPU_DEVICE_ID``, ``SIMULATOR.AGENT_0.RADIUS``:
  the navmesh is the dataset's);
- refused, with the key named, where agnav cannot do what the value asks;
- a component's node: ``TASK.<NAME>``, ``TASK.ACTIONS.<NAME>`` and sensor
  nodes under ``SIMULATOR`` that carry a ``TYPE`` are handed to the
  registered component of that type (agnav's own components check their
  keys; a harness's own read what they read);
- a harness's own key: one its code set on an ``agnav.vlnce.Config`` (its
  ``default.py`` over ``get_config()``), passed on unchecked.

Any other key is one neither habitat-lab nor the harness's code defines (a
typo, or a key only a yaml brings), and is an error that names it.
"""
from __future__ import annotations

import copy
import warnings
from types import SimpleNamespace
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple

SENSOR_DEFAULTS = _SENSOR = {"HEIGHT": 480, "WIDTH": 640, "HFOV": 90, "POSITION": [0, 1.25, 0],
           "ORIENTATION": [0.0, 0.0, 0.0]}

# habitat-lab 0.1.7's habitat/config/default.py (PYROBOT and the EQA/ObjectNav
# nodes are components or ignored), with VLN-CE's additions.
DEFAULTS: Dict[str, Any] = {
    "SEED": 100,
    "ENVIRONMENT": {
        "MAX_EPISODE_STEPS": 1000, "MAX_EPISODE_SECONDS": 10000000,
        "ITERATOR_OPTIONS": {"CYCLE": True, "SHUFFLE": True, "GROUP_BY_SCENE": True,
                             "NUM_EPISODE_SAMPLE": -1, "MAX_SCENE_REPEAT_EPISODES": -1,
                             "MAX_SCENE_REPEAT_STEPS": 10000, "STEP_REPETITION_RANGE": 0.2},
    },
    "TASK": {
        "TYPE": "Nav-v0", "SUCCESS_DISTANCE": 0.2, "SENSORS": [], "MEASUREMENTS": [],
        "GOAL_SENSOR_UUID": "pointgoal", "INSTRUCTION_SENSOR_UUID": "instruction",
        "POSSIBLE_ACTIONS": ["STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT"],
        "PANO_ROTATIONS": 12,
        # Components' nodes (habitat-lab's, then VLN-CE's), so a yaml that sets
        # only some of a node's keys keeps its TYPE.
        "SUCCESS": {"TYPE": "Success", "SUCCESS_DISTANCE": 0.2}, "SPL": {"TYPE": "SPL"},
        "SOFT_SPL": {"TYPE": "SoftSPL"}, "COLLISIONS": {"TYPE": "Collisions"},
        "DISTANCE_TO_GOAL": {"TYPE": "DistanceToGoal", "DISTANCE_TO": "POINT"},
        "TOP_DOWN_MAP": {"TYPE": "TopDownMap"}, "HEADING_SENSOR": {"TYPE": "HeadingSensor"},
        "COMPASS_SENSOR": {"TYPE": "CompassSensor"},
        "GPS_SENSOR": {"TYPE": "GPSSensor", "DIMENSIONALITY": 2},
        "POINTGOAL_SENSOR": {"TYPE": "PointGoalSensor", "GOAL_FORMAT": "POLAR",
                             "DIMENSIONALITY": 2},
        "INSTRUCTION_SENSOR": {"TYPE": "InstructionSensor"},
        "EPISODE_INFO": {"TYPE": "EpisodeInfo"},
        "GLOBAL_GPS_SENSOR": {"TYPE": "GlobalGPSSensor", "DIMENSIONALITY": 2},
        "SHORTEST_PATH_SENSOR": {"TYPE": "ShortestPathSensor", "GOAL_RADIUS": 0.5,
                                 "USE_ORIGINAL_FOLLOWER": False},
        "VLN_ORACLE_PROGRESS_SENSOR": {"TYPE": "VLNOracleProgressSensor"},
        "NDTW": {"TYPE": "NDTW", "SPLIT": "val_seen", "FDTW": True, "SUCCESS_DISTANCE": 3.0,
                 "GT_PATH": "data/datasets/R2R_VLNCE_v1-3_preprocessed/{split}/{split}_gt.json.gz"},
        "SDTW": {"TYPE": "SDTW"}, "PATH_LENGTH": {"TYPE": "PathLength"},
        "ORACLE_NAVIGATION_ERROR": {"TYPE": "OracleNavigationError"},
        "ORACLE_SUCCESS": {"TYPE": "OracleSuccess", "SUCCESS_DISTANCE": 3.0},
        "ORACLE_SPL": {"TYPE": "OracleSPL"}, "STEPS_TAKEN": {"TYPE": "StepsTaken"},
        "TOP_DOWN_MAP_VLNCE": {"TYPE": "TopDownMapVLNCE"},
        "ACTIONS": {"STOP": {"TYPE": "StopAction"}, "MOVE_FORWARD": {"TYPE": "MoveForwardAction"},
                    "TURN_LEFT": {"TYPE": "TurnLeftAction"},
                    "TURN_RIGHT": {"TYPE": "TurnRightAction"},
                    "LOOK_UP": {"TYPE": "LookUpAction"}, "LOOK_DOWN": {"TYPE": "LookDownAction"},
                    "TELEPORT": {"TYPE": "TeleportAction"}},
    },
    "SIMULATOR": {
        "TYPE": "Sim-v0", "ACTION_SPACE_CONFIG": "v0", "FORWARD_STEP_SIZE": 0.25,
        "SCENE": "data/scene_datasets/habitat-test-scenes/van-gogh-room.glb", "SEED": 100,
        "TURN_ANGLE": 10, "TILT_ANGLE": 15, "DEFAULT_AGENT_ID": 0,
        "RGB_SENSOR": dict(_SENSOR, TYPE="HabitatSimRGBSensor"),
        "DEPTH_SENSOR": dict(_SENSOR, TYPE="HabitatSimDepthSensor", MIN_DEPTH=0.0, MAX_DEPTH=10.0,
                             NORMALIZE_DEPTH=True),
        "SEMANTIC_SENSOR": dict(_SENSOR, TYPE="HabitatSimSemanticSensor"),
        "AGENT_0": {"HEIGHT": 1.5, "RADIUS": 0.1, "MASS": 32.0, "LINEAR_ACCELERATION": 20.0,
                    "ANGULAR_ACCELERATION": 4 * 3.14, "LINEAR_FRICTION": 0.5,
                    "ANGULAR_FRICTION": 1.0, "COEFFICIENT_OF_RESTITUTION": 0.0,
                    "SENSORS": ["RGB_SENSOR"], "IS_SET_START_STATE": False,
                    "START_POSITION": [0, 0, 0], "START_ROTATION": [0, 0, 0, 1]},
        "AGENTS": ["AGENT_0"],
        "HABITAT_SIM_V0": {"GPU_DEVICE_ID": 0, "GPU_GPU": False, "ALLOW_SLIDING": True,
                           "ENABLE_PHYSICS": False,
                           "PHYSICS_CONFIG_FILE": "./data/default.physics_config.json"},
    },
    "PYROBOT": {},
    "DATASET": {
        "TYPE": "PointNav-v1", "SPLIT": "train", "SCENES_DIR": "data/scene_datasets",
        "CONTENT_SCENES": ["*"],
        "DATA_PATH": "data/datasets/pointnav/habitat-test-scenes/v1/{split}/{split}.json.gz",
        "ROLES": ["guide"], "LANGUAGES": ["*"], "EPISODES_ALLOWED": ["*"],
        "EPISODES_TO_LOAD": None,
    },
}

# Keys that mean nothing here: accepted, and named in a warning when set to
# other than habitat-lab's default.
IGNORED = {
    "SIMULATOR.AGENT_0.HEIGHT": "the navmesh is the dataset's; a camera's height is its POSITION",
    "SIMULATOR.AGENT_0.RADIUS": "the navmesh is the dataset's (baked for its own radius)",
    "SIMULATOR.AGENT_0.MASS": "agnav has no physics",
    "SIMULATOR.AGENT_0.LINEAR_ACCELERATION": "agnav has no physics",
    "SIMULATOR.AGENT_0.ANGULAR_ACCELERATION": "agnav has no physics",
    "SIMULATOR.AGENT_0.LINEAR_FRICTION": "agnav has no physics",
    "SIMULATOR.AGENT_0.ANGULAR_FRICTION": "agnav has no physics",
    "SIMULATOR.AGENT_0.COEFFICIENT_OF_RESTITUTION": "agnav has no physics",
    "SIMULATOR.HABITAT_SIM_V0.GPU_DEVICE_ID": "agnav renders on the CPU",
    "SIMULATOR.HABITAT_SIM_V0.GPU_GPU": "agnav renders on the CPU",
    "SIMULATOR.HABITAT_SIM_V0.PHYSICS_CONFIG_FILE": "agnav has no physics",
    "SIMULATOR.SEED": "the simulator draws nothing at random but seeded navmesh points",
    "SIMULATOR.SCENE": "the scene is the episode's, from the agnav dataset",
    "DATASET.TYPE": "the episodes are the agnav dataset's (DATA_PATH)",
    "DATASET.SCENES_DIR": "the scenes are the agnav dataset's (DATA_PATH)",
    "DATASET.ROLES": "an agnav dataset holds one instruction per episode",
    "DATASET.LANGUAGES": "an agnav dataset holds one instruction per episode",
    "TASK.GOAL_SENSOR_UUID": "no point-goal sensor reads it here",
    "TASK.PANO_ROTATIONS": "no panorama sensor reads it here",
}
_IGNORED_SECTIONS = ("PYROBOT",)
# Values of ignored keys that say what agnav does anyway (no warning).
_SILENT = {"DATASET.TYPE": ("VLN-CE-v1", "R2RVLN-v1", "RxR-VLN-CE-v1")}
# Values agnav cannot honour: key -> (the only accepted values, why).
REQUIRED = {
    "SIMULATOR.HABITAT_SIM_V0.ALLOW_SLIDING": ((True,), "agnav's agent always slides along walls"),
    "SIMULATOR.HABITAT_SIM_V0.ENABLE_PHYSICS": ((False,), "agnav has no physics"),
    "SIMULATOR.DEFAULT_AGENT_ID": ((0,), "agnav has one agent"),
    "SIMULATOR.AGENTS": ((["AGENT_0"],), "agnav has one agent, AGENT_0"),
    "SIMULATOR.ACTION_SPACE_CONFIG": (("v0", "v1"), "agnav has habitat's v0 and v1 action spaces"),
}


class ConfigError(ValueError):
    """A config key habitat-lab would not know, or a value agnav cannot honour;
    the message names the key."""


def _is_node(value: Any) -> bool:
    return isinstance(value, (Mapping, SimpleNamespace)) or (
        hasattr(value, "__dict__") and not isinstance(value, (str, bytes, type))
        and not callable(value) and type(value).__module__ != "builtins")


def _items(node: Any) -> Iterator[Tuple[str, Any]]:
    if isinstance(node, Mapping):
        return iter(list(node.items()))
    return iter([(k, v) for k, v in vars(node).items() if not k.startswith("_")])


def to_plain(node: Any) -> Any:
    """A nested dict (lists copied) of a config node of any kind."""
    if _is_node(node):
        return {str(k): to_plain(v) for k, v in _items(node)}
    if isinstance(node, (list, tuple)):
        return [to_plain(v) for v in node]
    return node


class ConfigView:
    """A read-only view of one node of a merged config, with yacs's attribute
    and item access (``config.SUCCESS_DISTANCE``, ``config["TYPE"]``,
    ``config.get(key, default)``, ``items()``); ``path`` names the node."""

    def __init__(self, data: Dict[str, Any], path: str = "") -> None:
        object.__setattr__(self, "_data", data)
        object.__setattr__(self, "path", path)

    def _wrap(self, key: str, value: Any) -> Any:
        if isinstance(value, dict):
            return ConfigView(value, f"{self.path}.{key}" if self.path else key)
        return copy.copy(value) if isinstance(value, list) else value

    def __getattr__(self, key: str) -> Any:
        data = object.__getattribute__(self, "_data")
        if key not in data:
            raise AttributeError(f"config {self.path or '<root>'} has no key {key!r}")
        return self._wrap(key, data[key])

    def __getitem__(self, key: str) -> Any:
        if key not in self._data:
            raise KeyError(f"config {self.path or '<root>'} has no key {key!r}")
        return self._wrap(key, self._data[key])

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"config {self.path or '<root>'} is read-only (set {key} before "
                             "making the Env)")

    def __contains__(self, key: object) -> bool:
        return key in self._data

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def get(self, key: str, default: Any = None) -> Any:
        """The value of ``key``, or ``default`` when the node has none."""
        return self._wrap(key, self._data[key]) if key in self._data else default

    def keys(self) -> List[str]:
        """The node's keys."""
        return list(self._data)

    def items(self) -> List[Tuple[str, Any]]:
        """(key, value) pairs, nodes as views."""
        return [(k, self._wrap(k, v)) for k, v in self._data.items()]

    def is_frozen(self) -> bool:
        """Always True (yacs's: the Env's config cannot change under it)."""
        return True

    def clone(self) -> Dict[str, Any]:
        """A deep copy of the node as nested dicts (which Env(config=...) takes)."""
        return copy.deepcopy(self._data)

    def __repr__(self) -> str:
        return f"ConfigView({self.path or '<root>'}: {self._data!r})"


def _component(node: Any) -> bool:
    return _is_node(node) and any(k == "TYPE" for k, _ in _items(node))


def _merge(into: Dict[str, Any], user: Any, path: str, free: bool) -> None:
    """Overlays ``user`` on ``into``. ``free``: inside a component's node (its
    keys are the component's, checked where it is made)."""
    declared = getattr(user, "declared", ())  # a harness's default.py's keys (habitat_config)
    for key, value in _items(user):
        key = str(key)
        where = f"{path}.{key}" if path else key
        known = key in into
        if not known and key in declared:
            into[key] = to_plain(value)  # the harness's own key: its code reads it
            continue
        if not (known or free or _open_slot(path, value)):
            raise ConfigError(f"unknown config key {where} (habitat-lab 0.1.7 and VLN-CE define "
                              f"no such key; known here: {', '.join(sorted(into))})")
        if _is_node(value):
            target = into.get(key)
            if not isinstance(target, dict):
                if known and target is not None and not free:
                    raise ConfigError(f"config key {where} is a value, not a node")
                target = into[key] = {}
            # Inside a component's node (not a section's: SIMULATOR and TASK have a TYPE too).
            inside = free or path == "TASK.ACTIONS" or (path != "" and (
                _component(value) or "TYPE" in target))
            _merge(target, value, where, inside)
        else:
            if known and isinstance(into[key], dict) and not free:
                raise ConfigError(f"config key {where} is a node ({', '.join(into[key])}), "
                                  f"not a value: got {value!r}")
            into[key] = to_plain(value)


def _open_slot(path: str, value: Any) -> bool:
    # Where habitat-lab takes nodes of any name: task components, task
    # actions, simulator sensors; and the ignored PYROBOT section.
    if path in _IGNORED_SECTIONS or path.split(".")[0] in _IGNORED_SECTIONS:
        return True
    if path == "TASK.ACTIONS":
        return _is_node(value)
    return path in ("TASK", "SIMULATOR") and _component(value)


def _walk(data: Dict[str, Any], path: str = "") -> Iterator[Tuple[str, Any]]:
    for key, value in data.items():
        where = f"{path}.{key}" if path else key
        yield where, value
        if isinstance(value, dict):
            yield from _walk(value, where)


def _lookup(data: Dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        data = data[part]
    return data


def _check_values(merged: Dict[str, Any]) -> None:
    for key, (allowed, why) in REQUIRED.items():
        value = _lookup(merged, key)
        if value not in allowed:
            raise ConfigError(f"{key}: {value!r} cannot be honoured ({why}); it must be "
                              f"{' or '.join(map(repr, allowed))}")


def _warn_ignored(merged: Dict[str, Any], stacklevel: int) -> None:
    named = []
    for key, why in IGNORED.items():
        value = _lookup(merged, key)
        if value != _lookup(DEFAULTS, key) and value not in _SILENT.get(key, ()):
            named.append(f"{key}={_lookup(merged, key)!r} ({why})")
    for section in _IGNORED_SECTIONS:
        if merged.get(section):
            named.append(f"{section}.* (agnav has no real robot)")
    if named:
        warnings.warn("habitat-lab config keys that mean nothing in agnav, accepted and ignored: "
                      + "; ".join(named), UserWarning, stacklevel=stacklevel)


def read_task_config(config: Any, stacklevel: int = 3) -> ConfigView:
    """Merges ``config`` (any node kind; a VLN-CE experiment config's
    TASK_CONFIG or the task config itself) over habitat-lab's defaults,
    checks every key, warns once about the ignored ones, and returns a
    read-only view. ConfigError names the first bad key."""
    if config is None or not _is_node(config):
        raise ConfigError(f"a habitat-lab task config is a node (CfgNode, SimpleNamespace or "
                          f"dict), not {type(config).__name__}")
    merged = copy.deepcopy(DEFAULTS)
    _merge(merged, config, "", False)
    _check_values(merged)
    _warn_ignored(merged, stacklevel)
    return ConfigView(merged)


def node(view: ConfigView, dotted: str) -> ConfigView:
    """The sub-node at a dotted path, ConfigError naming it when absent."""
    current: Any = view
    for part in dotted.split("."):
        if not isinstance(current, ConfigView) or part not in current:
            raise ConfigError(f"config has no node {dotted}")
        current = current[part]
    if not isinstance(current, ConfigView):
        raise ConfigError(f"config key {dotted} is a value, not a node")
    return current


def check_keys(cfg: ConfigView, allowed: Sequence[str], ignored: Optional[Mapping[str, Any]] = None,
               stacklevel: int = 4) -> None:
    """For a component's node: ConfigError naming a key outside ``allowed`` and
    ``ignored``; a warning for ignored keys set to other than their default
    (``ignored`` maps key -> (default, why))."""
    ignored = ignored or {}
    for key in cfg.keys():
        if key not in allowed and key not in ignored:
            raise ConfigError(f"unknown config key {cfg.path}.{key} (its component reads "
                              f"{', '.join(sorted(set(allowed) | set(ignored)))})")
    named = [f"{cfg.path}.{k}={cfg[k]!r} ({why})" for k, (default, why) in ignored.items()
             if k in cfg and cfg[k] != default]
    if named:
        warnings.warn("config keys that mean nothing in agnav, accepted and ignored: "
                      + "; ".join(named), UserWarning, stacklevel=stacklevel)


def number(cfg: ConfigView, key: str, lo: float, hi: float, default: Any = None) -> float:
    """``cfg[key]`` (``default`` when absent) as a float in [lo, hi];
    ConfigError naming the key otherwise."""
    value = cfg.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        raise ConfigError(f"{cfg.path}.{key} must be a number in [{lo}, {hi}], not {value!r}")
    return float(value)


def names(cfg: ConfigView, key: str) -> List[str]:
    """``cfg[key]`` as a list of strings; ConfigError naming the key otherwise."""
    value = cfg.get(key)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{cfg.path}.{key} must be a list of names, not {value!r}")
    return value
