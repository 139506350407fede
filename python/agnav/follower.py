"""VLN-CE's ShortestPathFollowerCompat (habitat-lab 0.1.4's follower, the one
its dataset's gt actions come from), in its geodesic-path mode, over an
agnav simulator: the next discrete action along the shortest path to a goal.
"""
from __future__ import annotations

from typing import Any, Optional, Sequence, Union

import numpy as np

from .actions import HabitatSimActions
from .geometry import angle_between_quaternions, quaternion_from_two_vectors

EPSILON = 1e-6


class ShortestPathFollower:
    """``get_next_action(goal)``: None within ``goal_radius`` (geodesic metres)
    of the goal, else MOVE_FORWARD, TURN_LEFT or TURN_RIGHT (one-hot float32
    arrays with ``return_one_hot``). Probes a turn with the simulator and puts
    the agent back, as habitat's does (and, unlike habitat's, the previous
    step's collision flag too, so a Collisions measure still sees it)."""

    def __init__(self, sim: Any, goal_radius: float, return_one_hot: bool = True) -> None:
        self._sim = sim
        self._goal_radius = goal_radius
        self._return_one_hot = return_one_hot

    def _value(self, action: int) -> Union[int, np.ndarray]:
        if not self._return_one_hot:
            return action
        one_hot = np.zeros(len(HabitatSimActions), dtype=np.float32)
        one_hot[action] = 1
        return one_hot

    def get_next_action(self, goal_pos: Sequence[float]) -> Optional[Union[int, np.ndarray]]:
        """The next action toward ``goal_pos`` (None: arrived)."""
        state = self._sim.get_agent_state()
        if self._sim.geodesic_distance(state.position, goal_pos) <= self._goal_radius:
            return None
        points = self._sim.get_straight_shortest_path_points(state.position, goal_pos)
        if len(points) < 2:
            return self._value(HabitatSimActions.MOVE_FORWARD)
        forward = self._sim.forward_vector
        offset = EPSILON * np.cross(self._sim.up_vector, forward)
        grad = quaternion_from_two_vectors(forward, np.asarray(points[1] - points[0]) + offset)
        grad.x = 0
        grad = grad.normalized()
        return self._step_along(grad, state)

    def _step_along(self, grad: Any, state: Any) -> Union[int, np.ndarray]:
        alpha = angle_between_quaternions(grad, state.rotation)
        if alpha <= np.deg2rad(self._sim.habitat_config.TURN_ANGLE) + EPSILON:
            return self._value(HabitatSimActions.MOVE_FORWARD)
        collided = self._sim.previous_step_collided  # the probe must not hide the last step's
        self._sim.step_without_obs(HabitatSimActions.TURN_LEFT)
        better = angle_between_quaternions(grad, self._sim.get_agent_state().rotation) < alpha
        self._sim.set_agent_state(state.position, state.rotation, reset_sensors=False)
        self._sim._collided = collided
        return self._value(HabitatSimActions.TURN_LEFT if better else HabitatSimActions.TURN_RIGHT)
