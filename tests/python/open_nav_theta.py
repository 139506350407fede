"""Open-Nav's MoveHighToLowAction theta, run by test_ports in a fresh
interpreter (with or without numpy-quaternion): prints the quaternion type
agnav hands out, the start yaw, theta and the yaw after the action, as JSON.

    open_nav_theta.py DATASET_DIR
"""
import json
import math
import os
import pathlib
import sys

import numpy as np

import agnav
from agnav.habitat import HabitatSimActions
from agnav.vlnce import Env, SimulatorTaskAction, registry

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from harness_style import vlnce_task_config  # noqa: E402

seen = {}


@registry.register_simulator(name="Sim-v1")
class Simulator(agnav.habitat.HabitatSim):
    """Open-Nav's Sim-v1: agnav's HabitatSim already has step_without_obs."""


@registry.register_task_action
class MoveHighToLowAction(SimulatorTaskAction):
    def step(self, *args, angle, distance, **kwargs):
        init_state = self._sim.get_agent_state()
        forward_action = HabitatSimActions.MOVE_FORWARD
        init_forward = self._sim.get_agent(0).agent_config.action_space[forward_action].actuation.amount
        theta = np.arctan2(init_state.rotation.imag[1], init_state.rotation.real) + angle / 2
        if agnav.rotations.HAVE_NUMPY_QUATERNION:
            rotation = np.quaternion(np.cos(theta), 0, np.sin(theta), 0)  # as Open-Nav writes it
        else:
            rotation = agnav.rotations.Quaternion(np.cos(theta), 0, np.sin(theta), 0)
        seen.update(type=type(init_state.rotation).__name__, theta=float(theta))
        self._sim.set_agent_state(init_state.position, rotation)
        ksteps = int(distance // init_forward)
        output = self._sim.get_observations_at()
        for k in range(ksteps):
            if k == ksteps - 1:
                output = self._sim.step(forward_action)
            else:
                self._sim.step_without_obs(forward_action)
        return output


world = {"dir": pathlib.Path(sys.argv[1]).parent}
env = Env(config=vlnce_task_config(world, **{
    "SIMULATOR.TYPE": "Sim-v1",
    "TASK.POSSIBLE_ACTIONS": ["STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT", "HIGHTOLOW"],
    "TASK.ACTIONS.HIGHTOLOW": {"TYPE": "MoveHighToLowAction"},
    "TASK.MEASUREMENTS": ["STEPS_TAKEN"], "TASK.SENSORS": []}))
env.reset()
yaw0 = env.sim.get_agent_state().yaw
env.step({"action": 4, "action_args": {"angle": math.radians(40), "distance": 0.0}})
assert type(env.sim).__name__ == "Simulator" and env.get_metrics()["steps_taken"] == 1
print(json.dumps(dict(seen, yaw0=yaw0, yaw1=env.sim.get_agent_state().yaw)))
