"""The few names of habitat-lab's dataset factory and of habitat_baselines
that the harnesses' env code goes through, over agnav: ``make_dataset``
(VLN-CE's datasets: ``episodes``, ``get_scenes_to_load``),
``baseline_registry.register_env`` / ``get_env_class`` and ``make_env_fn``.
habitat_baselines' trainers, policies and observation transforms are not
here: they are the harnesses' neural-network side (docs/porting.md).
"""
from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional

from . import _agnav
from .config import read_task_config
from .episodes import VLNEpisode, _scene_name, load_episodes


class EpisodeDataset:
    """A VLN-CE dataset (``make_dataset``'s answer) over an agnav dataset:
    ``episodes`` (DATASET's filters applied), ``get_scenes_to_load(config)``,
    ``scene_from_scene_path``."""

    def __init__(self, config: Any = None) -> None:
        self.episodes: List[VLNEpisode] = []
        if config is not None:
            dataset_cfg = read_task_config({"DATASET": config}, stacklevel=4).DATASET
            self.episodes = load_episodes(_agnav.Dataset(dataset_cfg.DATA_PATH), dataset_cfg)

    @staticmethod
    def scene_from_scene_path(scene_path: str) -> str:
        """The scene's name: its file name without the extension (VLN-CE's)."""
        return _scene_name(scene_path)

    @classmethod
    def get_scenes_to_load(cls, config: Any) -> List[str]:
        """The sorted scene names of the config's episodes (VLN-CE's)."""
        return sorted({cls.scene_from_scene_path(e.scene_id) for e in cls(config).episodes})


def make_dataset(id_dataset: str, **kwargs: Any) -> EpisodeDataset:
    """habitat-lab's make_dataset for VLN-CE's types (VLN-CE-v1, R2RVLN-v1,
    RxR-VLN-CE-v1): an EpisodeDataset of ``config`` (none: empty)."""
    if id_dataset not in ("VLN-CE-v1", "R2RVLN-v1", "RxR-VLN-CE-v1"):
        raise ValueError(f"agnav reads VLN-CE's datasets (VLN-CE-v1, R2RVLN-v1, RxR-VLN-CE-v1) "
                         f"from agnav dataset directories, not {id_dataset!r}")
    return EpisodeDataset(kwargs.get("config"))


class BaselineRegistry:
    """habitat_baselines' baseline_registry, its env and trainer parts:
    ``register_env`` / ``register_trainer`` (decorators, name= or the class
    name), ``get_env`` / ``get_trainer``."""

    def __init__(self) -> None:
        self.envs: Dict[str, type] = {}
        self.trainers: Dict[str, type] = {}

    @staticmethod
    def _register(into: Dict[str, type], to_register: Optional[type], name: Optional[str]) -> Any:
        def wrap(cls: type) -> type:
            into[cls.__name__ if name is None else name] = cls
            return cls
        return wrap if to_register is None else wrap(to_register)

    def register_env(self, to_register: Optional[type] = None, *, name: Optional[str] = None) -> Any:
        """Registers an env class (Env or RLEnv subclass)."""
        return self._register(self.envs, to_register, name)

    def register_trainer(self, to_register: Optional[type] = None, *,
                         name: Optional[str] = None) -> Any:
        """Registers a trainer or evaluator class (the harness's own)."""
        return self._register(self.trainers, to_register, name)

    def get_env(self, name: str) -> Optional[type]:
        """The env class registered as ``name``."""
        return self.envs.get(name)

    def get_trainer(self, name: str) -> Optional[type]:
        """The trainer class registered as ``name``."""
        return self.trainers.get(name)


baseline_registry = BaselineRegistry()


def get_env_class(env_name: str) -> type:
    """habitat_baselines' get_env_class: the registered env class (KeyError naming it)."""
    cls = baseline_registry.get_env(env_name)
    if cls is None:
        raise KeyError(f"no env registered as {env_name!r} (baseline_registry.register_env)")
    return cls


def make_env_fn(config: Any, env_class: Callable[..., Any]) -> Any:
    """habitat_baselines' make_env_fn: env_class(config=config), seeded with
    the task config's SEED."""
    env = env_class(config=config)
    task = config["TASK_CONFIG"] if isinstance(config, dict) and "TASK_CONFIG" in config else \
        getattr(config, "TASK_CONFIG", config)
    seed = task.get("SEED", 100) if isinstance(task, dict) else getattr(task, "SEED", 100)
    env.seed(seed)
    return env
