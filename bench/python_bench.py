"""`agnav bench python` (installed beside the extension as agnav.bench):
get_observations() in a Python loop against the C++ render of the same rig at
the same pose, in the same run (a ratio: machines are shared and noisy), two
Simulators on two Python threads against one (rendering releases the GIL),
agnav.vlnce.Env.step (a turn, then VLN-CE's RGB 224 and depth 256
observations) against the C++ render of those two rigs, and a VectorEnv of
two such Envs (one render thread each, on two Python threads) against one
Env, in env steps per second (interleaved rounds; the ratio is the figure).

    python3 -m agnav.bench --dataset DIR --scene ID [--size 512] [--renders 20]
"""
import argparse
import json
import sys
import threading
import time

import agnav


def bench_env(ds, scene, n):
    """Env.step observations/s against the C++ render of its RGB and depth rigs."""
    split = next((s for s in ds.splits() if any(e["scene_id"] == scene for e in ds.episodes(s))), None)
    if split is None:
        return {}
    env = agnav.vlnce.Env(ds, split)
    while True:
        env.reset()
        if env.current_episode.scene == scene:
            break
    env.step(agnav.vlnce.TURN_LEFT)  # warm
    cpp_s, env_s = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            if env.episode_over:
                env.reset()
            env.step(agnav.vlnce.TURN_LEFT)
        env_s.append(time.perf_counter() - t0)
        cpp_s.append(sum(env._sim._render_seconds(n, c["width"], c["height"], c["hfov"],
                                                  c["position_y"])
                         for c in (agnav.vlnce.DEFAULT_CONFIG["rgb"],
                                   agnav.vlnce.DEFAULT_CONFIG["depth"])))
    cpp, py = min(cpp_s), min(env_s)
    return {"env_step_rate_hz": n / py, "env_cpp_rate_hz": n / cpp, "env_step_over_cpp": cpp / py}


def _step_seconds(step, n):
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    return time.perf_counter() - t0


def bench_vector_env(ds, split, scene, n):
    """Env steps/s of a VectorEnv of 2 habitat-config Envs against one."""
    config = {"ENVIRONMENT": {"MAX_EPISODE_STEPS": 100000,
                              "ITERATOR_OPTIONS": {"SHUFFLE": False, "MAX_SCENE_REPEAT_STEPS": -1}},
              "SIMULATOR": {"TURN_ANGLE": 15, "AGENT_0": {"SENSORS": ["RGB_SENSOR", "DEPTH_SENSOR"]},
                            "RGB_SENSOR": {"WIDTH": 224, "HEIGHT": 224},
                            "DEPTH_SENSOR": {"WIDTH": 256, "HEIGHT": 256}},
              "TASK": {"TYPE": "VLN-v0", "MEASUREMENTS": ["DISTANCE_TO_GOAL", "STEPS_TAKEN"]},
              "DATASET": {"TYPE": "VLN-CE-v1", "DATA_PATH": ds.path, "SPLIT": split,
                          "CONTENT_SCENES": [scene]}}
    single = agnav.vlnce.Env(config=config)
    single.reset()
    envs = agnav.vlnce.VectorEnv(env_fn_args=[(config,), (config,)], auto_reset_done=True)
    envs.reset()
    turn = agnav.habitat.HabitatSimActions.TURN_LEFT
    one_s, two_s = [], []
    for _ in range(3):  # interleaved rounds: both sides see the same machine
        one_s.append(_step_seconds(lambda: single.step(turn), n))
        two_s.append(_step_seconds(lambda: envs.step([turn, turn]), n))
    envs.close()
    one, two = n / min(one_s), 2 * n / min(two_s)
    print(f"  VectorEnv of 2 (one render thread each) {two:.1f} env steps/s, one Env {one:.1f} "
          f"(x{two / one:.2f})", file=sys.stderr)
    return {"vector_env_steps_per_s": two, "single_env_steps_per_s": one,
            "vector_env_over_single": two / one}


def bench_rig(sim, n):
    """get_observations() in a Python loop against the C++ render of the rig."""
    sim.get_observations()  # warm: the render pool and the arrays
    cpp_s, py_s = [], []
    for _ in range(3):  # interleaved rounds: both sides see the same machine
        cpp_s.append(sim._render_seconds(n))
        py_s.append(_step_seconds(sim.get_observations, n))
    obs = sim.get_observations()
    cpp, py = min(cpp_s), min(py_s)
    return {"cpp_rate_hz": n / cpp, "python_rate_hz": n / py, "python_over_cpp": cpp / py,
            "arrays": {k: [list(v.shape), str(v.dtype)] for k, v in obs.items()}}


def bench_threads(ds, scene, views, size, state, n):
    """Two single-threaded Simulators on two Python threads, against one
    thread running both loops: rendering releases the GIL."""
    sims = [agnav.Simulator(ds, scene, views=views, width=size, height=size, threads=1)
            for _ in range(2)]
    for s in sims:
        s.set_agent_state(*state)
        s.get_observations()  # warm
    serial_s, parallel_s = [], []
    for _ in range(3):
        serial_s.append(sum(_step_seconds(s.get_observations, n) for s in sims))
        threads = [threading.Thread(target=_step_seconds, args=(s.get_observations, n)) for s in sims]
        t0 = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        parallel_s.append(time.perf_counter() - t0)
    return {"two_threads_over_one": min(serial_s) / min(parallel_s)}


def main():
    ap = argparse.ArgumentParser(description="Python get_observations() vs C++ rendering")
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--scene", required=True)
    ap.add_argument("--views", type=int, default=4)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--renders", type=int, default=20)
    args = ap.parse_args()
    ds = agnav.Dataset(args.dataset)
    episodes = [e for split in ds.splits() for e in ds.episodes(split) if e["scene_id"] == args.scene]
    sim = agnav.Simulator(ds, args.scene, views=args.views, width=args.size, height=args.size)
    if episodes:
        sim.set_agent_state(sim.pathfinder.snap_point(episodes[0]["start_position"]),
                            rotation=episodes[0]["start_rotation"])
    result = bench_rig(sim, args.renders)
    result.update(bench_threads(ds, args.scene, args.views, args.size, sim.get_agent_state(),
                                args.renders))
    result.update(bench_env(ds, args.scene, args.renders))
    split = next((s for s in ds.splits() if any(e["scene_id"] == args.scene for e in ds.episodes(s))),
                 None)
    if split is not None:
        result.update(bench_vector_env(ds, split, args.scene, args.renders))
    print(json.dumps({**result, "benchmark": "python", "scene": args.scene, "views": args.views,
                      "size": args.size, "renders": args.renders}))


if __name__ == "__main__":
    main()
