"""habitat-lab 0.1.7's calls on agnav, one by one, against what habitat-lab
does (issue 36): the task config as yacs, SimpleNamespace or dict, its
unknown, ignored and refused keys; env.sim's calls and what they do to the
agent; named oriented sensors; episodes; hostile inputs."""
import math
import sys
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

import agnav
from agnav.config import ConfigError
from agnav.habitat import (HabitatSimActions, Quaternion, angle_between_quaternions,
                           quaternion_from_coeff, quaternion_rotate_vector, quaternion_to_list)
from agnav.vlnce import Env

from harness_style import cfg, vlnce_task_config


def namespace(d):
    return SimpleNamespace(**{k: namespace(v) if isinstance(v, dict) else v for k, v in d.items()})


@pytest.fixture(scope="module")
def env(world):
    e = Env(config=vlnce_task_config(world))
    e.reset()
    return e


def test_the_config_reads_the_same_from_yacs_namespace_and_dict(world):
    c = vlnce_task_config(world)
    plain = agnav.config.to_plain(c)
    runs = []
    for config in (c, namespace(plain), plain):
        e = Env(config=config)
        e.reset()
        for a in ("TURN_LEFT", 1, 1, {"action": "STOP"}):
            e.step(a)
        runs.append((e.current_episode.episode_id, e.get_metrics()))
    assert runs[0] == runs[1] == runs[2]


def test_an_unknown_key_is_an_error_naming_it(world):
    for key, message in [("SIMULATOR.TRUN_ANGLE", "SIMULATOR.TRUN_ANGLE"),
                         ("ENVIRONMENT.MAX_EPISODE_STPES", "ENVIRONMENT.MAX_EPISODE_STPES"),
                         ("TASK.NDTW.SPLT", "TASK.NDTW.SPLT"),
                         ("DATASET.SPLITS", "DATASET.SPLITS")]:
        with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
            Env(config=vlnce_task_config(world, **{key: 1}))
    # A key inside a harness's own component is the component's: accepted.
    Env(config=vlnce_task_config(world, **{"TASK.GLOBAL_GPS_SENSOR.DIMENSIONALITY": 3}))


def test_keys_that_mean_nothing_here_are_accepted_with_one_warning(world):
    config = vlnce_task_config(world, **{
        "DATASET.SCENES_DIR": "data/scene_datasets/", "SIMULATOR.HABITAT_SIM_V0.GPU_DEVICE_ID": 1,
        "SIMULATOR.AGENT_0.RADIUS": 0.18})
    with pytest.warns(UserWarning) as record:
        Env(config=config)
    messages = [str(w.message) for w in record if "mean nothing" in str(w.message)]
    assert len(messages) == 1
    for key in ("DATASET.SCENES_DIR", "GPU_DEVICE_ID", "AGENT_0.RADIUS"):
        assert key in messages[0]
    with pytest.warns(UserWarning, match="TASK.NDTW.GT_PATH"):
        Env(config=vlnce_task_config(world, **{"TASK.NDTW.GT_PATH": "data/v1-2/{split}_gt.json"}))


def test_values_agnav_cannot_honour_are_refused_naming_the_key(world):
    for key, value, message in [
            ("SIMULATOR.HABITAT_SIM_V0.ALLOW_SLIDING", False, "ALLOW_SLIDING"),
            ("SIMULATOR.ACTION_SPACE_CONFIG", "pyrobotnoisy", "ACTION_SPACE_CONFIG"),
            ("SIMULATOR.RGB_SENSOR.ORIENTATION", [0.3, 0, 0], "level cameras"),
            ("SIMULATOR.RGB_SENSOR.WIDTH", -4, "RGB_SENSOR.WIDTH"),
            ("SIMULATOR.DEPTH_SENSOR.MIN_DEPTH", 20.0, "MIN_DEPTH"),
            ("SIMULATOR.AGENT_0.SENSORS", ["RGB_SENSOR", "SEMANTIC_SENSOR"], "semantic"),
            ("SIMULATOR.AGENT_0.SENSORS", ["RGB_CAM"], "RGB_CAM"),
            ("SIMULATOR.TYPE", "Sim-v9", "Sim-v9"),
            ("TASK.MEASUREMENTS", ["TOP_DOWN_MAP_VLNCE"], "top-down"),
            ("TASK.MEASUREMENTS", ["POSITON"], "POSITON"),
            ("TASK.SUCCESS.SUCCESS_DISTANCE", "far", "SUCCESS_DISTANCE"),
            ("DATASET.DATA_PATH", "data/R2R/{split}/{split}.json.gz", "agnav dataset directory"),
            ("DATASET.SPLIT", "val_unseen", "val_unseen"),
            ("DATASET.EPISODES_ALLOWED", ["no-such-episode"], "no episodes")]:
        with pytest.raises(ConfigError, match=message):
            Env(config=vlnce_task_config(world, **{key: value}))
    with pytest.raises(ConfigError, match="is a node"):
        Env(config=vlnce_task_config(world, **{"SIMULATOR": 3}))
    with pytest.raises(ConfigError, match="not int"):
        Env(config=3)


def test_the_dataset_filters_and_iterator_options_are_honoured(world):
    ids = [str(e["episode_id"]) for e in world["episodes"]]
    e = Env(config=vlnce_task_config(world, **{"DATASET.EPISODES_ALLOWED": ids[1:3]}))
    assert [x.episode_id for x in e.episodes] == ids[1:3] and e.number_of_episodes == 2
    e = Env(config=vlnce_task_config(world, **{"DATASET.EPISODES_TO_LOAD": 3}))
    assert [x.episode_id for x in e.episodes] == ids[:3]
    ordered = Env(config=vlnce_task_config(world, **{"ENVIRONMENT.ITERATOR_OPTIONS.SHUFFLE": False}))
    assert [ordered.reset().get("instruction") and ordered.current_episode.episode_id
            for _ in ids] == ids
    shuffled = [Env(config=vlnce_task_config(world, SEED=s)) for s in (3, 3, 4)]
    orders = [[(x.reset(), x.current_episode.episode_id)[1] for _ in ids] for x in shuffled]
    assert orders[0] == orders[1] and sorted(orders[0]) == sorted(ids)
    once = Env(config=vlnce_task_config(world, **{"ENVIRONMENT.ITERATOR_OPTIONS.CYCLE": False,
                                                  "DATASET.EPISODES_TO_LOAD": 1}))
    once.reset()
    with pytest.raises(StopIteration):
        once.reset()


def test_episodes_are_vlnces(env, world):
    ep = env.current_episode
    assert ep.scene_id == world["episodes"][0]["scene_path"] and ep.scene_id.endswith(".glb")
    assert ep.scene_id.split("/")[-1].split(".")[0] == ep.scene  # VLN-CE's scene_from_scene_path
    assert isinstance(ep.episode_id, str) and isinstance(ep.trajectory_id, str)
    assert ep.instruction.instruction_id is None and ep.instruction.instruction_text
    m = agnav.score(ep, [ep.start_position], False, simulator=env.sim)  # the Env's own objects
    assert m["distance_to_goal"] == pytest.approx(env.get_metrics()["distance_to_goal"], abs=1e-5)


def test_sim_state_calls_do_what_habitats_do(env):
    sim = env.sim
    state = sim.get_agent_state()
    assert isinstance(state.rotation, Quaternion) and state.position.dtype == np.float32
    assert sim.set_agent_state(state.position, quaternion_to_list(state.rotation), reset_sensors=False) is True
    assert angle_between_quaternions(sim.get_agent_state().rotation, state.rotation) < 1e-6
    here = sim.get_observations_at()["rgb"]
    behind = quaternion_from_coeff([0, math.sin((state.yaw + math.pi) / 2), 0,
                                    math.cos((state.yaw + math.pi) / 2)])
    there = sim.get_observations_at(state.position, behind)["rgb"]
    assert not np.array_equal(here, there)
    assert sim.get_agent_state().yaw == pytest.approx(state.yaw)  # put back
    sim.get_observations_at(state.position, behind, keep_agent_at_new_pose=True)
    assert angle_between_quaternions(sim.get_agent_state().rotation, behind) < 1e-6
    assert np.array_equal(sim.get_observations_at()["rgb"], there)
    sim.set_agent_state(state.position, state.rotation)
    with pytest.raises(AssertionError):
        sim.get_agent_state(1)
    np.testing.assert_array_equal(sim.forward_vector, [0, 0, -1])
    np.testing.assert_array_equal(sim.up_vector, [0, 1, 0])


def test_sim_motion_counts_collisions_and_takes_live_amounts(env):
    sim = env.sim
    start = sim.get_agent_state()
    space = sim.get_agent(0).agent_config.action_space
    assert space[HabitatSimActions.TURN_LEFT].actuation.amount == 15
    space[HabitatSimActions.TURN_LEFT].actuation.amount = 90  # Open-Nav's observations_by_angles
    obs = sim.step(HabitatSimActions.TURN_LEFT)
    assert set(obs) == {"rgb", "depth"}
    assert sim.get_agent_state().yaw == pytest.approx(math.remainder(start.yaw + math.pi / 2, 2 * math.pi), abs=1e-6)
    space[HabitatSimActions.TURN_LEFT].actuation.amount = 15
    hit = False
    for _ in range(200):  # walk until a wall shortens a step
        sim.step_without_obs(HabitatSimActions.MOVE_FORWARD)
        if sim.previous_step_collided:
            hit = True
            break
    assert hit
    sim.get_observations_at()
    assert not sim.previous_step_collided  # as habitat's: no step, no collision
    sim.set_agent_state(start.position, start.rotation)


def test_sim_navigation_calls(env):
    sim, ep = env.sim, env.current_episode
    a, goal = ep.start_position, ep.goals[0].position
    d = sim.geodesic_distance(a, goal)
    assert d == pytest.approx(sim.pathfinder.geodesic_distance(a, goal))
    assert sim.geodesic_distance(a, [goal, a], ep) == pytest.approx(0, abs=1e-5)  # the nearest
    points = sim.get_straight_shortest_path_points(a, goal)
    assert sum(np.linalg.norm(q - p) for p, q in zip(points, points[1:])) == pytest.approx(d, abs=1e-4)
    assert sim.is_navigable(a) and not sim.is_navigable([a[0] + 1000, a[1], a[2]])
    assert math.isinf(sim.geodesic_distance(a, [a[0] + 1000, a[1], a[2]]))
    assert env.task.sensor_suite.get("progress") is not None


def test_named_oriented_sensors_are_rendered_as_the_agent_turned(world):
    sensors = {}
    for k in range(12):
        sensors[f"RGB_{30 * k}"] = {"TYPE": "HabitatSimRGBSensor", "WIDTH": 40, "HEIGHT": 30,
                                    "HFOV": 60, "ORIENTATION": [0, math.radians(30 * k), 0],
                                    "UUID": f"rgb_{30 * k}"}
    config = vlnce_task_config(world, **{f"SIMULATOR.{n}": s for n, s in sensors.items()},
                               **{"SIMULATOR.AGENT_0.SENSORS": ["DEPTH_SENSOR"] + list(sensors)})
    env = Env(config=config)
    obs = env.reset()
    assert obs["rgb_30"].shape == (30, 40, 3) and obs["depth"].shape == (48, 48, 1)
    state = env.sim.get_agent_state()
    for k in (1, 5, 11):
        yaw = state.yaw + math.radians(30 * k)
        turned = env.sim.get_observations_at(state.position, [0, math.sin(yaw / 2), 0, math.cos(yaw / 2)])
        assert np.array_equal(turned["rgb_0"], obs[f"rgb_{30 * k}"]), k


def test_renders_release_the_gil(env):
    """While one thread renders, another runs Python: its longest pause is far
    shorter than a render (which would hold it up whole if the GIL were kept)."""
    sim = env.sim
    size = 256
    while True:  # a render long enough to see (tens of milliseconds)
        t0 = time.perf_counter()
        sim._view(size, size, 90, 1.25)
        one = time.perf_counter() - t0
        if one > 0.04 or size >= 2048:
            break
        size *= 2
    def longest_pause():
        done, gaps = threading.Event(), []

        def render():
            for _ in range(4):
                sim._view(size, size, 90, 1.25)
            done.set()

        thread = threading.Thread(target=render)
        last = time.perf_counter()
        thread.start()
        while not done.is_set():
            now = time.perf_counter()
            gaps.append(now - last)
            last = now
        thread.join()
        return max(gaps)

    # On a loaded machine the OS may pause this thread too: the best of three
    # tries. A render that kept the GIL pauses it for a whole render every time.
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.001)
    try:
        pauses = [longest_pause() for _ in range(3)]
    finally:
        sys.setswitchinterval(interval)
    assert min(pauses) < 0.5 * one, (pauses, one, size)


def test_hostile_inputs_are_refused_with_what_differs(env):
    sim = env.sim
    p = sim.get_agent_state().position
    with pytest.raises(ValueError, match="pitch or roll"):
        sim.set_agent_state(p, [math.sin(0.2), 0, 0, math.cos(0.2)])
    with pytest.raises(ValueError, match="unit quaternion"):
        sim.set_agent_state(p, Quaternion(2, 0, 0, 0))
    with pytest.raises(ValueError):
        sim.set_agent_state([float("nan"), 0, 0], [0, 0, 0, 1])
    with pytest.raises(ValueError, match="rotation"):
        sim.set_agent_state(p, "north")
    with pytest.raises(KeyError, match="action space"):
        sim.step(HabitatSimActions.LOOK_UP)  # v0 has no look_up
    with pytest.raises(ValueError, match="POSSIBLE_ACTIONS"):
        env.step(9)
    with pytest.raises(ValueError, match="POSSIBLE_ACTIONS"):
        env.step("JUMP")
    with pytest.raises(ValueError, match="theta"):
        env.step({"action": "move_to", "action_args": {"theta": 0.1}})
    with pytest.raises(ValueError, match="action"):
        env.step([1])
    with pytest.raises(AttributeError, match="read-only"):
        env.sim.habitat_config.TURN_ANGLE = 30


def test_geometry_utils_are_habitat_labs():
    q = quaternion_from_coeff([0, math.sin(0.3), 0, math.cos(0.3)])
    assert (q.real, *q.imag) == pytest.approx((math.cos(0.3), 0, math.sin(0.3), 0))
    v = quaternion_rotate_vector(q, np.array([0, 0, -1.0]))
    assert v == pytest.approx([-math.sin(0.6), 0, -math.cos(0.6)])
    assert angle_between_quaternions(q, q * q) == pytest.approx(0.6)
    assert (q * q.inverse()) == Quaternion(1, 0, 0, 0) or angle_between_quaternions(q * q.inverse(), Quaternion(1, 0, 0, 0)) < 1e-12
    opposite = agnav.habitat.quaternion_from_two_vectors(np.array([0, 0, -1.0]), np.array([0, 0, 1.0]))
    assert quaternion_rotate_vector(opposite, [0, 0, -1]) == pytest.approx([0, 0, 1], abs=1e-6)
    assert len(HabitatSimActions) == 6 and HabitatSimActions.LOOK_DOWN == 5
    assert agnav.habitat.cartesian_to_polar(0.0, 2.0) == pytest.approx((2.0, math.pi / 2))


def test_get_config_reads_a_harness_yaml_as_habitat_does(world, tmp_path):
    """A harness's default.py builds on habitat's get_config() and merges its
    task yaml; the frozen result makes an Env."""
    from agnav.vlnce import Config as CN, get_config
    (tmp_path / "task.yaml").write_text(
        "ENVIRONMENT:\n  MAX_EPISODE_STEPS: 20\nSIMULATOR:\n  TURN_ANGLE: 30\n"
        "  AGENT_0:\n    SENSORS: [RGB_SENSOR]\n  RGB_SENSOR:\n    WIDTH: 32\n    HEIGHT: 32\n"
        f"TASK:\n  TYPE: VLN-v0\n  MEASUREMENTS: [DISTANCE_TO_GOAL, STEPS_TAKEN]\n"
        f"DATASET:\n  TYPE: VLN-CE-v1\n  SPLIT: val\n  DATA_PATH: {world['dir'] / 'ds'}\n")
    _C = get_config()
    _C.defrost()
    _C.TASK.POSITION = CN()
    _C.TASK.POSITION.TYPE = "Position"
    _C.merge_from_file(str(tmp_path / "task.yaml"))
    _C.merge_from_list(["ENVIRONMENT.MAX_EPISODE_STEPS", "3"])
    _C.freeze()
    with pytest.raises(AttributeError, match="immutable"):
        _C.SEED = 3
    assert _C.ENVIRONMENT.MAX_EPISODE_STEPS == 3 and _C.TASK.NDTW.FDTW is True
    e = Env(config=_C)
    e.reset()
    for _ in range(3):
        e.step("TURN_LEFT")
    assert e.episode_over and e.get_metrics()["steps_taken"] == 3
    assert e.sim.get_agent(0).agent_config.action_space[2].actuation.amount == 30


def test_a_harness_default_py_declares_its_own_keys(world, tmp_path):
    """Keys a harness's default.py sets over get_config() (CA-Nav's
    DATASET.split_num, Open-Nav's TASK.ACTIONS.HIGHTOLOW) are its own and
    pass; a key only its yaml brings (CA-Nav's DATASET.LLM_REPLYS_PATH, read
    by its own dataset class) is an error naming it, as a typo is."""
    from agnav.vlnce import Config as CN, get_config
    _C = get_config()
    _C.defrost()
    _C.DATASET.split_num = 0
    _C.DATASET.split_rank = 0
    _C.TASK.ACTIONS.HIGHTOLOW = CN()
    _C.TASK.ACTIONS.HIGHTOLOW.TYPE = "MoveHighToLowAction"
    _C.merge_from_other_cfg(agnav.config.to_plain(vlnce_task_config(world)))
    config = _C.clone()
    config.freeze()
    assert config.DATASET.split_num == 0 and "split_num" in config.DATASET.declared
    Env(config=config)
    config.defrost()
    (tmp_path / "extra.yaml").write_text("DATASET:\n  LLM_REPLYS_PATH: data/replies.json\n")
    config.merge_from_file(str(tmp_path / "extra.yaml"))
    with pytest.raises(ConfigError, match="DATASET.LLM_REPLYS_PATH"):
        Env(config=config)


def test_before_the_first_reset_the_episode_is_not_over_and_a_step_asserts(world):
    # habitat-lab 0.1.7's Env: _episode_over starts False; step() before
    # reset() fails its assertion "Cannot call step before calling reset".
    e = Env(config=vlnce_task_config(world))
    assert e.episode_over is False
    with pytest.raises(AssertionError, match="before calling reset"):
        e.step("MOVE_FORWARD")
    e.reset()
    assert e.episode_over is False
    e.step("STOP")
    assert e.episode_over is True
    with pytest.raises(AssertionError, match="Episode over"):
        e.step("MOVE_FORWARD")
