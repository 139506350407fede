"""habitat-lab's simulator actions (``habitat.sims.habitat_simulator.actions``)
and the habitat-sim action specs a simulator's agent holds:
``sim.get_agent(0).agent_config.action_space[HabitatSimActions.TURN_LEFT]
.actuation.amount`` is the turn in degrees that the next ``sim.step`` takes,
and a harness may change it (Open-Nav does), as in habitat-sim.
"""
from __future__ import annotations

from typing import Any, Dict, Iterator, Optional

_DEFAULT_ACTIONS = ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT", "LOOK_UP", "LOOK_DOWN")


class HabitatSimActionsSingleton:
    """habitat-lab's extendable enum of action names -> ids: STOP 0,
    MOVE_FORWARD 1, TURN_LEFT 2, TURN_RIGHT 3, LOOK_UP 4, LOOK_DOWN 5, then
    whatever ``extend_action_space`` adds. Names cannot be removed or renumbered."""

    def __init__(self) -> None:
        object.__setattr__(self, "_known_actions", {n: i for i, n in enumerate(_DEFAULT_ACTIONS)})

    def extend_action_space(self, name: str) -> int:
        """Adds ``name`` as the next id and returns it (AssertionError when known)."""
        assert name not in self._known_actions, "Cannot register an action name twice"
        self._known_actions[name] = len(self._known_actions)
        return self._known_actions[name]

    def has_action(self, name: str) -> bool:
        """Whether ``name`` is a registered action name."""
        return name in self._known_actions

    def __getattr__(self, name: str) -> int:
        try:
            return self._known_actions[name]
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, name: str) -> int:
        return self._known_actions[name]

    def __len__(self) -> int:
        return len(self._known_actions)

    def __iter__(self) -> Iterator[str]:
        return iter(self._known_actions)


HabitatSimActions = HabitatSimActionsSingleton()


class ActuationSpec:
    """habitat-sim's ActuationSpec: ``amount`` (metres for a forward step,
    degrees for a turn)."""

    def __init__(self, amount: float) -> None:
        self.amount = amount


class ActionSpec:
    """habitat-sim's ActionSpec: the agent action's ``name`` (move_forward,
    turn_left, turn_right, look_up, look_down, stop) and its ``actuation``."""

    def __init__(self, name: str, actuation: Optional[ActuationSpec] = None) -> None:
        self.name = name
        self.actuation = actuation


class AgentConfiguration:
    """habitat-sim's AgentConfiguration as agnav's agent has it: ``height``
    and ``radius`` (metres, as configured; the navmesh is the dataset's) and
    ``action_space`` {action id: ActionSpec}."""

    def __init__(self, height: float, radius: float, action_space: Dict[Any, ActionSpec]) -> None:
        self.height = height
        self.radius = radius
        self.action_space = action_space


def action_space_v0(forward_step_size: float, turn_angle: float) -> Dict[Any, ActionSpec]:
    """habitat-lab's "v0" action space configuration: stop, move_forward,
    turn_left, turn_right with the config's amounts."""
    return {
        HabitatSimActions.STOP: ActionSpec("stop"),
        HabitatSimActions.MOVE_FORWARD: ActionSpec("move_forward", ActuationSpec(forward_step_size)),
        HabitatSimActions.TURN_LEFT: ActionSpec("turn_left", ActuationSpec(turn_angle)),
        HabitatSimActions.TURN_RIGHT: ActionSpec("turn_right", ActuationSpec(turn_angle)),
    }


def action_space_v1(forward_step_size: float, turn_angle: float,
                    tilt_angle: float) -> Dict[Any, ActionSpec]:
    """habitat-lab's "v1": v0 plus look_up and look_down by the tilt angle
    (agnav's cameras are level: stepping either raises)."""
    space = action_space_v0(forward_step_size, turn_angle)
    space[HabitatSimActions.LOOK_UP] = ActionSpec("look_up", ActuationSpec(tilt_angle))
    space[HabitatSimActions.LOOK_DOWN] = ActionSpec("look_down", ActuationSpec(tilt_angle))
    return space
