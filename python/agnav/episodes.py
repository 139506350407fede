"""VLN-CE's episodes over an agnav dataset, and habitat-lab 0.1.7's episode
iterator (cycle, shuffle, group by scene, sampling, forced scene switches),
with the filters VLN-CE's and Open-Nav's datasets read from ``DATASET``
(``CONTENT_SCENES``, ``EPISODES_ALLOWED``, ``EPISODES_TO_LOAD``).
"""
from __future__ import annotations

import random
from itertools import groupby
from typing import Any, Dict, Iterator, List, Optional, Sequence

import numpy as np

from .config import ConfigError, ConfigView


class InstructionData:
    """VLN-CE's instruction: ``instruction_text``, ``instruction_tokens`` and
    ``instruction_id`` (None when the dataset has none, as R2R-CE)."""

    def __init__(self, text: str, tokens: List[int], instruction_id: Optional[str] = None) -> None:
        self.instruction_text = text
        self.instruction_tokens = tokens
        self.instruction_id = instruction_id


Instruction = InstructionData  # agnav's older name


class NavigationGoal:
    """habitat's NavigationGoal: ``position`` [x, y, z] and success ``radius``."""

    def __init__(self, position: List[float], radius: Optional[float]) -> None:
        self.position = position
        self.radius = radius


Goal = NavigationGoal  # agnav's older name


class VLNEpisode:
    """VLN-CE's VLNExtendedEpisode: ``episode_id`` and ``trajectory_id`` as
    str (VLN-CE casts them), ``scene_id`` the scene's file path as the source
    episodes give it (VLN-CE's maps take ``scene_id.split('/')[-2]``),
    ``start_position``, ``start_rotation`` [x, y, z, w], ``goals``,
    ``instruction``, ``reference_path``, ``info``; ``scene`` is agnav's scene id."""

    def __init__(self, d: Dict[str, Any]) -> None:
        self._dict = d
        self.episode_id = str(d["episode_id"])
        self.trajectory_id = None if d.get("trajectory_id") is None else str(d["trajectory_id"])
        self.scene = d["scene_id"]
        self.scene_id = d.get("scene_path") or d["scene_id"]
        self.start_position = d["start_position"]
        self.start_rotation = d["start_rotation"]
        self.goals = [NavigationGoal(g["position"], g.get("radius")) for g in d["goals"]]
        ins = d["instruction"]
        self.instruction = InstructionData(ins["instruction_text"], ins.get("instruction_tokens", []),
                                           ins.get("instruction_id"))
        self.reference_path = d["reference_path"]
        self.info = dict(d.get("info") or {})
        self._shortest_path_cache = None

    def as_dict(self) -> Dict[str, Any]:
        """The episode as ``agnav.Dataset.episodes`` gives it (what agnav.score reads)."""
        return self._dict

    def __repr__(self) -> str:
        return f"VLNEpisode(episode_id={self.episode_id!r}, scene_id={self.scene_id!r})"


def _filter(episodes: List[VLNEpisode], cfg: ConfigView) -> List[VLNEpisode]:
    scenes = cfg.CONTENT_SCENES
    if "*" not in scenes:
        want = set(scenes)
        episodes = [e for e in episodes if e.scene in want or _scene_name(e.scene_id) in want]
    allowed = cfg.EPISODES_ALLOWED
    if allowed is not None and "*" not in allowed:
        want = {str(a) for a in allowed}
        episodes = [e for e in episodes if e.episode_id in want]
    count = cfg.EPISODES_TO_LOAD
    if count:
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise ConfigError(f"DATASET.EPISODES_TO_LOAD must be a count, not {count!r}")
        episodes = episodes[:count]
    return episodes


def _scene_name(scene_path: str) -> str:
    # VLN-CE's scene_from_scene_path: the file name without its extension.
    return scene_path.replace("\\", "/").split("/")[-1].split(".")[0]


def load_episodes(dataset: Any, cfg: ConfigView) -> List[VLNEpisode]:
    """The episodes of DATASET.SPLIT of the agnav dataset, filtered as the config says."""
    split = cfg.SPLIT
    if split not in dataset.splits():
        raise ConfigError(f"DATASET.SPLIT {split!r} is not a split of {dataset.path} "
                          f"(its splits: {', '.join(dataset.splits())})")
    return _filter([VLNEpisode(d) for d in dataset.episodes(split)], cfg)


class EpisodeIterator(Iterator[VLNEpisode]):
    """habitat-lab 0.1.7's EpisodeIterator, option for option, over a private
    generator seeded as habitat seeds the global one (so the same SEED gives
    habitat's order)."""

    def __init__(self, episodes: Sequence[VLNEpisode], cycle: bool = True, shuffle: bool = False,
                 group_by_scene: bool = True, max_scene_repeat_episodes: int = -1,
                 max_scene_repeat_steps: int = -1, num_episode_sample: int = -1,
                 step_repetition_range: float = 0.2, seed: Optional[int] = None) -> None:
        self._random = random.Random(seed) if seed else random.Random()
        episodes = list(episodes)
        if num_episode_sample >= 0:
            rng = np.random.RandomState(seed) if seed else np.random
            episodes = list(rng.choice(episodes, num_episode_sample, replace=False))
        self.episodes, self.cycle, self.shuffle = episodes, cycle, shuffle
        self.group_by_scene = group_by_scene
        if shuffle:
            self._random.shuffle(self.episodes)
        if group_by_scene:
            self.episodes = self._group_scenes(self.episodes)
        self.max_scene_repetition_episodes = max_scene_repeat_episodes
        self.max_scene_repetition_steps = max_scene_repeat_steps
        self.step_repetition_range = step_repetition_range
        self._rep_count, self._step_count = -1, 0
        self._prev_scene_id: Optional[str] = None
        self._iterator = iter(self.episodes)
        self._set_shuffle_intervals()

    def __iter__(self) -> "EpisodeIterator":
        return self

    def __next__(self) -> VLNEpisode:
        self._forced_scene_switch_if()
        episode = next(self._iterator, None)
        if episode is None:
            if not self.cycle:
                raise StopIteration
            self._iterator = iter(self.episodes)
            if self.shuffle:
                self._shuffle()
            episode = next(self._iterator)
        if self._prev_scene_id not in (None, episode.scene_id):
            self._rep_count, self._step_count = 0, 0
        self._prev_scene_id = episode.scene_id
        return episode

    def _forced_scene_switch(self) -> None:
        groups = [list(g) for _, g in groupby(self._iterator, key=lambda e: e.scene_id)]
        if len(groups) > 1:
            groups = groups[1:] + groups[0:1]
        self._iterator = iter(sum(groups, []))

    def _shuffle(self) -> None:
        episodes = list(self._iterator)
        self._random.shuffle(episodes)
        if self.group_by_scene:
            episodes = self._group_scenes(episodes)
        self._iterator = iter(episodes)

    def _group_scenes(self, episodes: List[VLNEpisode]) -> List[VLNEpisode]:
        order: Dict[str, int] = {}
        for e in episodes:
            order.setdefault(e.scene_id, len(order))
        return sorted(episodes, key=lambda e: order[e.scene_id])

    def step_taken(self) -> None:
        """Counts a step toward MAX_SCENE_REPEAT_STEPS."""
        self._step_count += 1

    def _randomize(self, value: int) -> int:
        r = self.step_repetition_range
        return self._random.randint(int(value * (1 - r)), int(value * (1 + r)))

    def _set_shuffle_intervals(self) -> None:
        eps, steps = self.max_scene_repetition_episodes, self.max_scene_repetition_steps
        self._max_rep_episode = eps if eps > 0 else None
        self._max_rep_step = self._randomize(steps) if steps > 0 else None

    def _forced_scene_switch_if(self) -> None:
        do_switch = False
        self._rep_count += 1
        if self._max_rep_episode is not None and self._rep_count >= self._max_rep_episode:
            do_switch = True
        if self._max_rep_step is not None and self._step_count >= self._max_rep_step:
            do_switch = True
        if do_switch:
            self._forced_scene_switch()
            self._set_shuffle_intervals()


def iterator_of(episodes: List[VLNEpisode], env_cfg: ConfigView, seed: int) -> EpisodeIterator:
    """ENVIRONMENT.ITERATOR_OPTIONS (lower-cased, as habitat-lab passes them) and SEED."""
    options = {k.lower(): v for k, v in env_cfg.ITERATOR_OPTIONS.items()}
    return EpisodeIterator(episodes, seed=seed, **options)
