"""The harnesses' own calls, written as VLN-CE, Open-Nav and CA-Nav write
them, against agnav.habitat and agnav.vlnce (issue 36): a gt follower over
env.sim, VLN-CE's inference info, Open-Nav's waypoint action and its theta,
CA-Nav's look-around and its measure, and the VectorEnv loop of their
trainers."""
import json
import math
import os
import subprocess
import sys
from collections import defaultdict

import numpy as np
import pytest

import agnav
from agnav.habitat import (HabitatSimActions, angle_between_quaternions, cartesian_to_polar,
                           quaternion_from_coeff, quaternion_rotate_vector)
from agnav.vlnce import Env, Measure, RLEnv, SimulatorTaskAction, VectorEnv, registry

from harness_style import GtFollower, MoveHighToLowAction, vlnce_task_config  # noqa: F401

HERE = os.path.dirname(os.path.abspath(__file__))


def heading_of(rotation):
    """VLN-CE's get_info heading (vlnce_baselines/common/environments.py)."""
    heading_vector = quaternion_rotate_vector(rotation.inverse(), np.array([0, 0, -1]))
    return cartesian_to_polar(-heading_vector[2], heading_vector[0])[1]


def test_gt_follower_over_env_sim_reaches_sr_1(world):
    env = Env(config=vlnce_task_config(world, **{
        "ENVIRONMENT.ITERATOR_OPTIONS.SHUFFLE": False,
        "ENVIRONMENT.ITERATOR_OPTIONS.MAX_SCENE_REPEAT_STEPS": -1}))
    assert env.sim.habitat_config.FORWARD_STEP_SIZE == 0.25
    stats = defaultdict(float)
    for _ in range(len(env.episodes)):
        obs = env.reset()
        assert set(obs) == {"rgb", "depth", "instruction", "shortest_path_sensor", "progress"}
        follower = GtFollower(env.sim, goal_radius=0.5)
        goal = env.current_episode.goals[0].position
        while not env.episode_over:
            action = follower.get_next_action(goal)
            obs = env.step({"action": HabitatSimActions.STOP if action is None else action})
            state = env.sim.get_agent_state()
            assert heading_of(state.rotation) == pytest.approx(state.yaw, abs=1e-6)
        assert env.task.is_stop_called
        for m, v in env.get_metrics().items():
            stats[m] += v
    n = len(env.episodes)
    assert stats["success"] / n == 1.0
    assert 0 < stats["spl"] / n <= 1 and stats["steps_taken"] / n > 10


def test_vlnce_inference_env_reports_the_trajectory(world):
    class VLNCEInferenceEnv(VLNCEDaggerEnv):  # VLN-CE's: get_info is the agent's pose
        def get_info(self, observations):
            return self.get_agent_info()

    config = vlnce_task_config(world, **{"TASK.MEASUREMENTS": [], "TASK.SENSORS": []})
    env = VLNCEInferenceEnv(config)
    env.reset()
    infos = [env.get_info(None)]
    for action in [HabitatSimActions.TURN_LEFT, HabitatSimActions.MOVE_FORWARD, "STOP"]:
        obs, reward, done, info = env.step(action)
        infos.append(info)
    assert done and infos[-1]["stop"] and not infos[-2]["stop"]
    trajectory = env.habitat_env.trajectory()
    assert [round(i["heading"], 5) for i in infos] == [round(s["heading"], 5) for s in trajectory]
    assert infos[0]["heading"] == pytest.approx(
        heading_of(quaternion_from_coeff(env.current_episode.start_rotation)), abs=1e-6)
    with pytest.raises(AssertionError, match="Episode over"):
        env.step(HabitatSimActions.MOVE_FORWARD)


@registry.register_measure
class Position(Measure):
    """Open-Nav's and CA-Nav's POSITION measure, as they write it."""

    cls_uuid = "position"

    def __init__(self, sim, config, *args, **kwargs):
        self._sim = sim
        self._config = config
        super().__init__(**kwargs)

    def _get_uuid(self, *args, **kwargs):
        return self.cls_uuid

    def reset_metric(self, episode, *args, **kwargs):
        self._metric = {"distance": [], "position": []}
        self.update_metric(episode)

    def update_metric(self, episode, *args, **kwargs):
        current_position = self._sim.get_agent_state().position
        if len(self._metric["position"]) > 0:
            if (current_position == self._metric["position"][-1]).all():
                return
        distance = self._sim.geodesic_distance(
            current_position, [goal.position for goal in episode.goals], episode)
        self._metric["position"].append(self._sim.get_agent_state().position)
        self._metric["distance"].append(distance)


@registry.register_sensor
class SensorPoseSensor(agnav.vlnce.Sensor):
    """CA-Nav's sensor_pose, its heading taken as VLN-CE's (CA-Nav's own uses
    quaternion.as_euler_angles)."""

    def __init__(self, sim, config, *args, **kwargs):
        super().__init__(config=config)
        self._sim = sim
        self.episode_start = False

    def _get_uuid(self, *args, **kwargs):
        return "sensor_pose"

    def _get_sensor_type(self, *args, **kwargs):
        return agnav.vlnce.SensorTypes.TACTILE

    def get_observation(self, observations, *args, episode, **kwargs):
        state = self._sim.get_agent_state()
        return [float(-state.position[2]), float(-state.position[0]), heading_of(state.rotation)]


def canav_config(world):
    """CA-Nav's zs_vlnce_task.yaml over the test world (cameras smaller)."""
    return vlnce_task_config(world, **{
        "SEED": 0, "ENVIRONMENT.MAX_EPISODE_STEPS": 250,
        "SIMULATOR.ACTION_SPACE_CONFIG": "v1", "SIMULATOR.TURN_ANGLE": 30,
        "SIMULATOR.AGENT_0.HEIGHT": 0.88,
        "SIMULATOR.RGB_SENSOR": {"WIDTH": 64, "HEIGHT": 48, "HFOV": 79, "POSITION": [0, 0.88, 0],
                                 "TYPE": "HabitatSimRGBSensor"},
        "SIMULATOR.DEPTH_SENSOR": {"WIDTH": 64, "HEIGHT": 48, "HFOV": 79, "MIN_DEPTH": 0.5,
                                   "MAX_DEPTH": 5.0, "POSITION": [0, 0.88, 0]},
        "TASK.SENSORS": ["INSTRUCTION_SENSOR", "SENSOR_POSE_SENSOR", "HEADING_SENSOR"],
        "TASK.SENSOR_POSE_SENSOR": {"TYPE": "SensorPoseSensor"},
        "TASK.POSSIBLE_ACTIONS": ["STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT", "LOOK_UP",
                                  "LOOK_DOWN"],
        "TASK.MEASUREMENTS": ["DISTANCE_TO_GOAL", "SUCCESS", "SPL", "NDTW", "PATH_LENGTH",
                              "ORACLE_SUCCESS", "STEPS_TAKEN", "POSITION"],
        "TASK.POSITION": {"TYPE": "Position"},
        "DATASET.SPLIT": "val"})


class VLNCEDaggerEnv(RLEnv):
    """VLN-CE's and Open-Nav's VLNCEDaggerEnv (metrics as info), with Open-Nav's
    get_agent_info."""

    def get_reward_range(self):
        return (0.0, 0.0)

    def get_reward(self, observations):
        return 0.0

    def get_done(self, observations):
        return self._env.episode_over

    def get_info(self, observations):
        return self.habitat_env.get_metrics()

    def get_agent_info(self):
        agent_state = self._env.sim.get_agent_state()
        return {"position": agent_state.position.tolist(),
                "heading": heading_of(agent_state.rotation),
                "stop": self._env.task.is_stop_called}


class ZeroShotEnv(VLNCEDaggerEnv):
    """CA-Nav's VLNCEZeroShotEnv (the same env, holding its pose sensor)."""

    def __init__(self, config, dataset=None):
        super().__init__(config, dataset)
        self.sensor_pose_sensor = self.habitat_env.task.sensor_suite.get("sensor_pose")


def test_canav_look_around_returns_to_its_heading_and_its_measure_is_reported(world):
    with pytest.warns(UserWarning, match="AGENT_0.HEIGHT"):
        envs = VectorEnv(make_env_fn=lambda c, cls: cls(c), env_fn_args=((canav_config(world), ZeroShotEnv),),
                         auto_reset_done=False)
    obs = envs.reset()
    start = envs.call_at(0, "habitat_env").sim.get_agent_state()
    assert obs[0]["rgb"].shape == (48, 64, 3) and obs[0]["depth"].shape == (48, 64, 1)
    assert obs[0]["depth"].max() <= 1.0  # normalised over [0.5, 5]
    headings = []
    for step in range(0, 12):
        outputs = envs.step([{"action": HabitatSimActions.TURN_LEFT}])
        obs, _, dones, infos = [list(x) for x in zip(*outputs)]
        assert not dones[0]
        headings.append(float(obs[0]["heading"][0]))
    end = envs.call_at(0, "habitat_env").sim.get_agent_state()
    assert angle_between_quaternions(start.rotation, end.rotation) < 1e-5
    assert np.allclose(start.position, end.position)
    steps = np.diff(np.unwrap([heading_of(start.rotation)] + headings))
    assert np.allclose(steps, math.radians(30), atol=1e-5)  # 30 degrees each, 360 in all
    assert infos[0]["steps_taken"] == 12
    assert len(infos[0]["position"]["position"]) == 1  # CA-Nav's measure: no move, no new point
    assert infos[0]["position"]["distance"][0] == pytest.approx(infos[0]["distance_to_goal"])
    with pytest.raises(NotImplementedError, match="level cameras"):
        envs.step([{"action": "LOOK_UP"}])
    envs.close()


def test_open_nav_waypoint_action_is_one_step_and_turns_by_its_angle(world):
    config = vlnce_task_config(world, **{
        "TASK.POSSIBLE_ACTIONS": ["STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT", "HIGHTOLOW"],
        "TASK.ACTIONS.HIGHTOLOW": {"TYPE": "MoveHighToLowAction"},
        "TASK.MEASUREMENTS": ["DISTANCE_TO_GOAL", "STEPS_TAKEN", "PATH_LENGTH", "COLLISIONS"]})
    env = Env(config=config)
    env.reset()
    yaw0 = env.sim.get_agent_state().yaw
    env.step({"action": 4, "action_args": {"angle": math.radians(40), "distance": 0.6}})
    m = env.get_metrics()
    assert m["steps_taken"] == 1  # one task action, two forward steps inside it
    assert env.sim.get_agent_state().yaw == pytest.approx(math.remainder(yaw0 + math.radians(40), 2 * math.pi), abs=1e-6)
    assert m["path_length"] == pytest.approx(0.5, abs=1e-4) or m["collisions"]["count"] > 0
    assert set(m["collisions"]) == {"count", "is_collision"}


def test_open_nav_theta_with_numpy_quaternion_and_the_fallback(world, tmp_path):
    """Open-Nav's theta = arctan2(rotation.imag[1], rotation.real) + angle / 2,
    with this process's fallback type and, in a subprocess, with np.quaternion
    (a stand-in of numpy-quaternion's API: the package is not in Debian)."""
    assert not agnav.rotations.HAVE_NUMPY_QUATERNION
    script = os.path.join(HERE, "open_nav_theta.py")
    results = []
    for standin in (False, True):
        env = dict(os.environ)
        if standin:
            env["PYTHONPATH"] = os.path.join(HERE, "standin") + os.pathsep + env.get("PYTHONPATH", "")
        out = subprocess.run([sys.executable, script, str(world["dir"] / "ds")], env=env,
                             capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    fallback, numpy_quaternion = results
    assert fallback["type"] == "Quaternion" and numpy_quaternion["type"] == "quaternion"
    for r in results:
        assert r["theta"] == pytest.approx(r["yaw0"] / 2 + math.radians(20), abs=1e-6)
        assert r["yaw1"] == pytest.approx(math.remainder(r["yaw0"] + math.radians(40), 2 * math.pi), abs=1e-6)
    assert fallback["theta"] == pytest.approx(numpy_quaternion["theta"], abs=1e-12)


def _gt_actions(world):
    return {str(e["episode_id"]): list(e["gt"]["actions"]) for e in world["episodes"]}


def _run_single(world, episode_id):
    env = VLNCEDaggerEnv(vlnce_task_config(world, **{"DATASET.EPISODES_ALLOWED": [episode_id]}))
    env.reset()
    for a in _gt_actions(world)[episode_id]:
        _, _, done, info = env.step(a)
        if done:
            break
    if not done:
        _, _, done, info = env.step(HabitatSimActions.STOP)
    return info


def test_vector_env_of_4_gives_the_metrics_of_4_single_envs(world):
    ids = [str(e["episode_id"]) for e in world["episodes"]][:4]
    configs = [vlnce_task_config(world, **{"DATASET.EPISODES_ALLOWED": [i]}) for i in ids]
    envs = VectorEnv(make_env_fn=lambda c, cls: cls(c),
                     env_fn_args=tuple(zip(configs, [VLNCEDaggerEnv] * 4)), auto_reset_done=False)
    assert envs.num_envs == 4 and envs.number_of_episodes == [1, 1, 1, 1]
    envs.reset()
    todo = {i: _gt_actions(world)[i] + [HabitatSimActions.STOP] for i in ids}
    finished = {}
    while envs.num_envs > 0:
        current = [str(e.episode_id) for e in envs.current_episodes()]
        assert all(isinstance(envs.call_at(k, "get_agent_info", {})["heading"], float)
                   for k in range(envs.num_envs))
        outputs = envs.step([{"action": todo[i].pop(0)} for i in current])
        _, _, dones, infos = [list(x) for x in zip(*outputs)]
        for k in reversed(range(envs.num_envs)):
            if dones[k]:
                finished[current[k]] = infos[k]
                envs.pause_at(k)
    envs.resume_all()
    assert envs.num_envs == 4
    envs.close()
    for i in ids:
        single = _run_single(world, i)
        assert finished[i] == pytest.approx(single, abs=1e-12), i
        assert finished[i]["success"] == 1.0


def test_no_flush_to_zero_in_python_after_a_render(world):
    """A render used to leave FTZ/DAZ on in the calling thread (issue 36,
    item 7): the user's numpy then flushed denormals to zero."""
    world["sim"].get_observations()
    assert np.float64(1e-310) * 1.0 != 0
    env = Env(config=vlnce_task_config(world))
    env.reset()
    env.step(HabitatSimActions.MOVE_FORWARD)
    assert np.float64(1e-310) * 1.0 != 0
    assert np.float32(1e-40) * np.float32(1.0) != 0


def test_construct_envs_as_the_harnesses_write_it(world):
    """CA-Nav's and Open-Nav's construct_envs: make_dataset's scenes split over
    the envs, an env class from baseline_registry, habitat_baselines'
    make_env_fn, ThreadedVectorEnv."""
    from agnav.vlnce import (ThreadedVectorEnv, baseline_registry, get_env_class, make_dataset,
                             make_env_fn)
    from harness_style import cfg

    baseline_registry.register_env(VLNCEDaggerEnv, name="VLNCEDaggerEnv")
    config = cfg({"TASK_CONFIG": vlnce_task_config(world, SEED=100), "NUM_ENVIRONMENTS": 2,
                  "ENV_NAME": "VLNCEDaggerEnv"})
    task = config.TASK_CONFIG
    scenes = make_dataset(task.DATASET.TYPE).get_scenes_to_load(task.DATASET)
    assert scenes == [world["episodes"][0]["scene_path"].split("/")[-1].split(".")[0]]
    configs = []
    for proc_id in range(config.NUM_ENVIRONMENTS):
        proc_config = config.clone()
        proc_config.TASK_CONFIG.SEED += proc_id
        proc_config.TASK_CONFIG.DATASET.CONTENT_SCENES = scenes
        configs.append(proc_config)
    env_classes = [get_env_class(config.ENV_NAME)] * 2
    envs = ThreadedVectorEnv(make_env_fn=make_env_fn, env_fn_args=tuple(zip(configs, env_classes)),
                             auto_reset_done=False)
    assert envs.number_of_episodes == [len(world["episodes"])] * 2
    envs.reset()
    outputs = envs.step([HabitatSimActions.MOVE_FORWARD, HabitatSimActions.TURN_LEFT])
    assert [info["steps_taken"] for _, _, _, info in outputs] == [1, 1]
    assert envs.call(["get_agent_info", "get_agent_info"])[0]["stop"] is False
    envs.close()
    with pytest.raises(ValueError, match="PointNav-v1"):
        make_dataset("PointNav-v1")


@registry.register_task_action
class MoveHighToLowActionEval(SimulatorTaskAction):
    """Open-Nav's HIGHTOLOWEVAL: the waypoint move, with each sub-step's
    position and collision in the observations."""

    def step(self, *args, angle, distance, **kwargs):
        init_state = self._sim.get_agent_state()
        forward_action = HabitatSimActions.MOVE_FORWARD
        init_forward = self._sim.get_agent(0).agent_config.action_space[forward_action].actuation.amount
        theta = np.arctan2(init_state.rotation.imag[1], init_state.rotation.real) + angle / 2
        self._sim.set_agent_state(init_state.position, agnav.rotations.make_quaternion(
            np.cos(theta), 0, np.sin(theta), 0))
        positions, collisions = [], []
        ksteps = int(distance // init_forward)
        for k in range(ksteps):
            if k == ksteps - 1:
                output = self._sim.step(forward_action)
            else:
                self._sim.step_without_obs(forward_action)
            positions.append(self._sim.get_agent_state().position)
            collisions.append(self._sim.previous_step_collided)
        output["positions"] = positions
        output["collisions"] = collisions
        return output


def _oracle_waypoint(sim, goal):
    """The choice an oracle makes among Open-Nav's candidates: toward the next
    corner of the shortest path, up to 2 m."""
    state = sim.get_agent_state()
    points = sim.get_straight_shortest_path_points(state.position, goal)
    d = np.asarray(points[1] if len(points) > 1 else goal, dtype=np.float64) - state.position
    angle = math.remainder(math.atan2(-d[0], -d[2]) - state.yaw, 2 * math.pi)
    distance = max(0.25, min(2.0, 0.25 * math.floor(np.hypot(d[0], d[2]) / 0.25)))
    return angle, distance


def test_open_nav_metric_code_agrees_with_score_opennav(world):
    """Open-Nav's _eval_llm bookkeeping and metric formulas (fastdtw replaced by
    agnav.dtw, which equals it) against agnav.score(protocol="opennav")."""
    env = Env(config=vlnce_task_config(world, **{
        "TASK.POSSIBLE_ACTIONS": ["STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT", "HIGHTOLOW"],
        "TASK.ACTIONS.HIGHTOLOW": {"TYPE": "MoveHighToLowActionEval"},
        "TASK.MEASUREMENTS": ["POSITION", "STEPS_TAKEN"], "TASK.POSITION": {"TYPE": "Position"},
        "TASK.SENSORS": []}))
    gt = {str(e["episode_id"]): e["gt"]["locations"] for e in world["episodes"]}
    for _ in range(len(env.episodes)):
        env.reset()
        ep = env.current_episode
        current_path = [np.array(ep.start_position)]
        collisions, dense, moves, flags = [], [list(ep.start_position)], [0], [False]
        step_length = 4
        for step in range(1, step_length + 1):
            angle, distance = _oracle_waypoint(env.sim, ep.goals[0].position)
            ob = env.step({"action": 4, "action_args": {"angle": angle, "distance": distance}})
            dense += [p.tolist() for p in ob["positions"]]
            moves += [step] * len(ob["positions"])
            flags += list(ob["collisions"])
            if step < step_length:  # Open-Nav's last move never reaches change_current_path
                current_path += list(ob.pop("positions"))
                collisions += list(ob.pop("collisions"))
        info = env.get_metrics()
        positions_ = np.array(current_path).astype(float)
        distance = np.array(info["position"]["distance"]).astype(float)
        metric = {"distance_to_goal": distance[-1], "success": 1.0 if distance[-1] <= 3.0 else 0.0,
                  "oracle_success": 1.0 if (distance <= 3.0).any() else 0.0,
                  "path_length": np.linalg.norm(positions_[1:] - positions_[:-1], axis=1).sum(),
                  "collisions": np.array(collisions).mean(), "steps_taken": info["steps_taken"]}
        metric["spl"] = metric["success"] * distance[0] / max(distance[0], metric["path_length"])
        metric["ndtw"] = np.exp(-agnav.dtw(positions_, gt[ep.episode_id]) / (len(gt[ep.episode_id]) * 3.0))
        mine = agnav.score(ep, dense, False, protocol="opennav", simulator=env.sim, moves=moves,
                           collided=flags, reference="gt")
        for key, value in metric.items():
            assert mine[key] == pytest.approx(value, abs=1e-12), (ep.episode_id, key)


class HandcraftedAgent(agnav.vlnce.Agent):
    """VLN-CE's HandcraftedAgent: a random number of right turns, 37 forward
    steps, STOP (actions as numpy integers, as np.random gives them)."""

    def __init__(self, rng):
        self.rng = rng
        self.reset()

    def reset(self):
        self.forward_steps = 37
        self.turns = int(self.rng.integers(0, int(360 / 15) + 1))

    def act(self, observations):
        if self.turns > 0:
            self.turns -= 1
            return {"action": np.int64(HabitatSimActions.TURN_RIGHT)}
        if self.forward_steps > 0:
            self.forward_steps -= 1
            return {"action": np.int64(HabitatSimActions.MOVE_FORWARD)}
        return {"action": HabitatSimActions.STOP}


def test_vlnce_evaluate_agent_as_written(world):
    """VLN-CE's nonlearning evaluate_agent: the experiment config edited as it
    edits it (sensors off, iterator options, NDTW and SDTW splits), Env on its
    TASK_CONFIG, the measures averaged."""
    from agnav.vlnce import Config, get_config
    config = Config({"EVAL": {"SPLIT": "val", "EPISODE_COUNT": 3}})
    config.TASK_CONFIG = get_config()
    config.TASK_CONFIG.defrost()
    config.TASK_CONFIG.merge_from_other_cfg(agnav.config.to_plain(vlnce_task_config(world)))
    config.TASK_CONFIG.TASK.MEASUREMENTS.append("SDTW")
    split = config.EVAL.SPLIT
    config.TASK_CONFIG.SIMULATOR.AGENT_0.SENSORS = []
    config.TASK_CONFIG.TASK.SENSORS = []
    config.TASK_CONFIG.ENVIRONMENT.ITERATOR_OPTIONS.SHUFFLE = False
    config.TASK_CONFIG.ENVIRONMENT.ITERATOR_OPTIONS.MAX_SCENE_REPEAT_STEPS = -1
    config.TASK_CONFIG.DATASET.SPLIT = split
    config.TASK_CONFIG.TASK.NDTW.SPLIT = split
    config.TASK_CONFIG.TASK.SDTW.SPLIT = split
    config.freeze()
    with pytest.warns(UserWarning, match="TASK.NDTW.SPLIT"):
        env = Env(config=config.TASK_CONFIG)
    agent = HandcraftedAgent(np.random.default_rng(0))
    stats = defaultdict(float)
    num_episodes = min(config.EVAL.EPISODE_COUNT, len(env.episodes))
    for _ in range(num_episodes):
        obs = env.reset()
        assert obs == {}  # every sensor off
        agent.reset()
        while not env.episode_over:
            obs = env.step(agent.act(obs))
        for m, v in env.get_metrics().items():
            stats[m] += v
    stats = {k: v / num_episodes for k, v in stats.items()}
    assert set(stats) == {"distance_to_goal", "success", "spl", "ndtw", "path_length",
                          "oracle_success", "steps_taken", "sdtw"}
    assert 38 <= stats["steps_taken"] <= 38 + 24 and 0 < stats["ndtw"] < 1
