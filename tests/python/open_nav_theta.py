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

import agnav
from agnav.vlnce import Env, registry

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from harness_style import MoveHighToLowAction, vlnce_task_config  # noqa: E402


@registry.register_simulator(name="Sim-v1")
class Simulator(agnav.habitat.HabitatSim):
    """Open-Nav's Sim-v1: agnav's HabitatSim already has step_without_obs."""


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
print(json.dumps(dict(MoveHighToLowAction.seen, yaw0=yaw0, yaw1=env.sim.get_agent_state().yaw)))
