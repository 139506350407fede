"""VLN-CE's task as habitat-lab's ``Env`` runs it, over agnav: a harness
written for VLN-CE (``env.reset()``, ``env.step(action)``,
``env.episode_over``, ``env.get_metrics()``) ports by changing its imports.

Defaults are VLN-CE's R2R task (``habitat_extensions/config/vlnce_task.yaml``):
500 actions at most, 0.25 m forward steps and 15 degree turns with sliding,
RGB 224x224 and depth 256x256 (HFOV 90, 1.25 m up; depth clipped to 0-10 m,
normalised to [0, 1], HxWx1), success within 3 m after STOP. Actions are
habitat-lab's ids 0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT (or
their names), or a waypoint ``{"action": "move_to", "theta": t, "rho": r}``
run as the harness runs it. Metrics come from agnav's own metric code under
VLN-CE's measure names.

Memory: the current episode's scene only, loaded once; the RGB and depth
views (each of its own size and field of view) are rendered from it.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import _agnav

STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2, 3
ACTIONS = {"STOP": STOP, "MOVE_FORWARD": MOVE_FORWARD, "TURN_LEFT": TURN_LEFT,
           "TURN_RIGHT": TURN_RIGHT}
_STEP_NAMES = {MOVE_FORWARD: "move_forward", TURN_LEFT: "turn_left", TURN_RIGHT: "turn_right"}

DEFAULT_CONFIG: Dict[str, Any] = {
    "max_episode_steps": 500,
    "success_distance": 3.0,
    "rgb": {"width": 224, "height": 224, "hfov": 90.0, "position_y": 1.25},
    "depth": {"width": 256, "height": 256, "hfov": 90.0, "position_y": 1.25,
              "min_depth": 0.0, "max_depth": 10.0, "normalize_depth": True},
}


class Instruction:
    """habitat's InstructionData: ``instruction_text`` and its tokens."""

    def __init__(self, text: str, tokens: List[int]) -> None:
        self.instruction_text = text
        self.instruction_tokens = tokens


class Goal:
    """habitat's NavigationGoal: ``position`` [x, y, z] and success ``radius``."""

    def __init__(self, position: List[float], radius: float) -> None:
        self.position = position
        self.radius = radius


class VLNEpisode:
    """habitat's VLNEpisode: attribute access, ``episode_id`` a str."""

    def __init__(self, d: Dict[str, Any]) -> None:
        self._dict = d
        self.episode_id = str(d["episode_id"])
        self.trajectory_id = d.get("trajectory_id")
        self.scene_id = d["scene_id"]
        self.start_position = d["start_position"]
        self.start_rotation = d["start_rotation"]
        self.goals = [Goal(g["position"], g["radius"]) for g in d["goals"]]
        self.instruction = Instruction(d["instruction"]["instruction_text"],
                                       d["instruction"].get("instruction_tokens", []))
        self.reference_path = d["reference_path"]
        self.info = d.get("info", {})


def _merged(config: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in DEFAULT_CONFIG.items()}
    for key, value in (config or {}).items():
        if key not in out:
            raise ValueError(f"unknown config key {key!r} (known: {sorted(out)})")
        if isinstance(out[key], dict):
            unknown = set(value) - set(out[key])
            if unknown:
                raise ValueError(f"unknown keys {sorted(unknown)} in config[{key!r}]")
            out[key].update(value)
        else:
            out[key] = value
    return out


class Env:
    """VLN-CE's Env over one split of an agnav dataset. Not thread-safe: one
    Env per thread (its simulators are safe, its episode state is not)."""

    def __init__(self, dataset: Union[str, "_agnav.Dataset"], split: str,
                 config: Optional[Dict[str, Any]] = None) -> None:
        self._dataset = _agnav.Dataset(dataset) if isinstance(dataset, str) else dataset
        self.config = _merged(config)
        self.episodes = [VLNEpisode(d) for d in self._dataset.episodes(split)]
        if not self.episodes:
            raise ValueError(f"split {split!r} of {self._dataset.path} has no episodes")
        self._next = 0
        self._scene = None
        self._sim = None
        self.current_episode: Optional[VLNEpisode] = None
        self._over = True

    # habitat-lab's Env ------------------------------------------------------
    @property
    def episode_over(self) -> bool:
        """True after STOP or the step limit (and before the first reset)."""
        return self._over

    def reset(self) -> Dict[str, Any]:
        """The next episode (in the split's order, then again from the first):
        the agent at its start; returns the first observations."""
        from . import Simulator  # the package's (habitat-lab's agent state)

        self.current_episode = self.episodes[self._next % len(self.episodes)]
        self._next += 1
        ep = self.current_episode
        if ep.scene_id != self._scene:
            self._sim = Simulator(self._dataset, ep.scene_id, views=1, threads=1,
                                  max_depth_m=self.config["depth"]["max_depth"])
            self._scene = ep.scene_id
        self._sim.set_agent_state(ep.start_position, ep.start_rotation)
        self._over = False
        self._steps = 0
        self._stopped = False
        position, yaw = self._pose()
        self._states = [{"position": position, "heading": yaw, "stop": False}]
        self._collided: List[bool] = [False]
        return self._observations()

    def step(self, action: Union[int, str, Dict[str, Any]]) -> Dict[str, Any]:
        """One action (an id, a name, {"action": id or name}, or a move_to
        waypoint); returns the observations after it."""
        if self._over:
            raise RuntimeError("Episode over, call reset before calling step")
        if isinstance(action, dict):
            name = action.get("action")
            if name == "move_to":
                return self._move_to(float(action["theta"]), float(action["rho"]))
            action = name
        a = ACTIONS.get(action, action) if isinstance(action, str) else action
        if a not in (STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT):
            raise ValueError(f"action must be 0-3 or {sorted(ACTIONS)}, not {action!r}")
        if a == STOP:
            self._stopped = True
            self._record(False, stop=True)
        else:
            self._record(self._sim.step(_STEP_NAMES[a]))
        return self._observations()

    def get_metrics(self) -> Dict[str, float]:
        """VLN-CE's measures of the episode so far, by agnav's metric code:
        distance_to_goal, success, spl, ndtw, sdtw, path_length,
        oracle_success, steps_taken, collisions."""
        ep = self.current_episode
        if ep is None:
            raise RuntimeError("call reset first")
        path = [s["position"] for s in self._states]
        return _agnav.score(ep._dict, path, self._stopped, simulator=self._sim,
                            success_distance_m=self.config["success_distance"],
                            actions=self._steps, collided=self._collided)

    def trajectory(self) -> List[Dict[str, Any]]:
        """The episode in VLN-CE's inference format (a state per action after
        the start): what ``agnav import trajectories`` reads."""
        return [dict(s) for s in self._states]

    # ------------------------------------------------------------------------
    def _pose(self):
        """The agent's position (double precision) and yaw."""
        position, yaw = _agnav.Simulator.get_agent_state(self._sim)
        return list(position), yaw

    def _append(self, position, yaw: float, collided: bool, stop: bool = False) -> None:
        self._steps += 1
        self._states.append({"position": list(map(float, position)), "heading": yaw, "stop": stop})
        self._collided.append(bool(collided))
        if stop or self._steps >= self.config["max_episode_steps"]:
            self._over = True

    def _record(self, collided: bool, stop: bool = False) -> None:
        position, yaw = self._pose()
        self._append(position, yaw, collided, stop)

    def _move_to(self, theta: float, rho: float) -> Dict[str, Any]:
        # As the harness executes it (nav/motion.h): the turn's actions, then
        # the forward steps; the episode ends at the step limit.
        before, _ = self._pose()
        moved = self._sim.move_to(theta, rho)
        _, yaw = self._pose()
        turns = max(0, moved["actions"] - len(moved["path"]))
        states = [(before, False)] * turns + list(zip(moved["path"], moved["collided"]))
        for position, collided in states:
            if self._over:
                break
            self._append(position, yaw, collided)
        return self._observations()

    def _view(self, sensor: str) -> Dict[str, Any]:
        c = self.config[sensor]
        return self._sim._view(c["width"], c["height"], c["hfov"], c["position_y"])

    def _observations(self) -> Dict[str, Any]:
        rgb = self._view("rgb")["rgb_0"]
        depth = self._view("depth")["depth_0"]
        d = self.config["depth"]
        # In place: the rendered array is this observation's own.
        np.clip(depth, d["min_depth"], d["max_depth"], out=depth)
        if d["normalize_depth"]:
            depth -= d["min_depth"]
            depth *= np.float32(1.0 / (d["max_depth"] - d["min_depth"]))
        ep = self.current_episode
        return {"rgb": rgb, "depth": depth[:, :, None],
                "instruction": {"text": ep.instruction.instruction_text,
                                "tokens": ep.instruction.instruction_tokens}}
