"""What the ports' tests share: a yacs-like config node (yacs is not packaged
in Debian; a CfgNode is a dict with attribute access, which is all agnav
reads), VLN-CE's R2R task config over the test world, and a gt follower
written against ``env.sim`` as VLN-CE's ShortestPathFollowerCompat is (its
calls, its arithmetic; our own code)."""
import copy

import numpy as np

import agnav
from agnav.habitat import (HabitatSimActions, angle_between_quaternions,
                           quaternion_from_two_vectors)
from agnav.vlnce import SimulatorTaskAction, registry


class CfgNode(dict):
    """yacs's CfgNode as habitat's Config uses it: a dict with attribute access."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name, value):
        self[name] = value

    def clone(self):
        return copy.deepcopy(self)

    def defrost(self):
        pass

    def freeze(self):
        pass


def cfg(d):
    """A nested CfgNode of nested dicts."""
    return CfgNode({k: cfg(v) if isinstance(v, dict) else v for k, v in d.items()})


def vlnce_task_config(world, size=48, **overrides):
    """VLN-CE's vlnce_task.yaml (R2R), its data paths pointed at the test world
    and its cameras made small; overrides are dotted keys."""
    c = {
        "ENVIRONMENT": {"MAX_EPISODE_STEPS": 500},
        "SIMULATOR": {
            "ACTION_SPACE_CONFIG": "v0", "AGENT_0": {"SENSORS": ["RGB_SENSOR", "DEPTH_SENSOR"]},
            "FORWARD_STEP_SIZE": 0.25, "TURN_ANGLE": 15,
            "HABITAT_SIM_V0": {"GPU_DEVICE_ID": 0, "ALLOW_SLIDING": True},
            "RGB_SENSOR": {"WIDTH": size, "HEIGHT": size, "HFOV": 90, "TYPE": "HabitatSimRGBSensor"},
            "DEPTH_SENSOR": {"WIDTH": size, "HEIGHT": size},
        },
        "TASK": {
            "TYPE": "VLN-v0", "SUCCESS_DISTANCE": 3.0,
            "SENSORS": ["INSTRUCTION_SENSOR", "SHORTEST_PATH_SENSOR", "VLN_ORACLE_PROGRESS_SENSOR"],
            "INSTRUCTION_SENSOR_UUID": "instruction",
            "POSSIBLE_ACTIONS": ["STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT"],
            "MEASUREMENTS": ["DISTANCE_TO_GOAL", "SUCCESS", "SPL", "NDTW", "PATH_LENGTH",
                             "ORACLE_SUCCESS", "STEPS_TAKEN"],
            "SUCCESS": {"SUCCESS_DISTANCE": 3.0}, "SPL": {"SUCCESS_DISTANCE": 3.0},
            "NDTW": {"GT_PATH": "data/datasets/R2R_VLNCE_v1-3_preprocessed/{split}/{split}_gt.json.gz"},
        },
        "DATASET": {"TYPE": "VLN-CE-v1", "SPLIT": "val", "DATA_PATH": str(world["dir"] / "ds")},
    }
    for dotted, value in overrides.items():
        node = c
        *parents, leaf = dotted.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return cfg(c)


EPSILON = 1e-6


class GtFollower:
    """VLN-CE's ShortestPathFollowerCompat in geodesic_path mode, as a harness
    writes it against env.sim."""

    def __init__(self, sim, goal_radius):
        assert getattr(sim, "geodesic_distance", None) is not None
        self._sim = sim
        self._goal_radius = goal_radius

    def get_next_action(self, goal_pos):
        if self._sim.geodesic_distance(self._sim.get_agent_state().position, goal_pos) <= self._goal_radius:
            return None
        points = self._sim.get_straight_shortest_path_points(
            self._sim.get_agent_state().position, goal_pos)
        if len(points) < 2:
            return HabitatSimActions.MOVE_FORWARD
        max_grad_dir = quaternion_from_two_vectors(
            self._sim.forward_vector,
            points[1] - points[0] + EPSILON * np.cross(self._sim.up_vector, self._sim.forward_vector))
        max_grad_dir.x = 0
        max_grad_dir = max_grad_dir.normalized()  # np.normalized(q) with numpy-quaternion
        current_state = self._sim.get_agent_state()
        alpha = angle_between_quaternions(max_grad_dir, current_state.rotation)
        if alpha <= np.deg2rad(self._sim.habitat_config.TURN_ANGLE) + EPSILON:
            return HabitatSimActions.MOVE_FORWARD
        self._sim.step(HabitatSimActions.TURN_LEFT)
        best = (HabitatSimActions.TURN_LEFT
                if angle_between_quaternions(max_grad_dir, self._sim.get_agent_state().rotation) < alpha
                else HabitatSimActions.TURN_RIGHT)
        self._sim.set_agent_state(current_state.position, current_state.rotation, reset_sensors=False)
        return best


@registry.register_task_action
class MoveHighToLowAction(SimulatorTaskAction):
    """Open-Nav's HIGHTOLOW waypoint action as it writes it: np.quaternion when
    numpy-quaternion is installed (else agnav's Quaternion); ``seen`` keeps
    the quaternion type it was handed and its theta."""

    seen = {}

    def step(self, *args, angle, distance, **kwargs):
        init_state = self._sim.get_agent_state()
        forward_action = HabitatSimActions.MOVE_FORWARD
        init_forward = self._sim.get_agent(0).agent_config.action_space[forward_action].actuation.amount
        theta = np.arctan2(init_state.rotation.imag[1], init_state.rotation.real) + angle / 2
        if agnav.rotations.HAVE_NUMPY_QUATERNION:
            rotation = np.quaternion(np.cos(theta), 0, np.sin(theta), 0)
        else:
            rotation = agnav.rotations.Quaternion(np.cos(theta), 0, np.sin(theta), 0)
        self.seen.update(type=type(init_state.rotation).__name__, theta=float(theta))
        self._sim.set_agent_state(init_state.position, rotation)
        output = self._sim.get_observations_at()
        ksteps = int(distance // init_forward)
        for k in range(ksteps):
            if k == ksteps - 1:
                output = self._sim.step(forward_action)
            else:
                self._sim.step_without_obs(forward_action)
        return output
