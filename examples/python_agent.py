#!/usr/bin/env python3
"""A small agent loop over agnav's Python module: it plays one episode with
the AgenticNav tools (query_depth, move_to, stop) and scores it with agnav's
metrics. The policy is a heuristic, not a VLM: it probes a grid of floor
pixels with query_depth and takes the move whose preview brings it closest
to the goal by geodesic distance (privileged, as agnav's oracle), and stops
within 1.5 m of the goal or when no move helps.

    PYTHONPATH=build/python python3 examples/python_agent.py DATASET [--split val] [--episode ID]

Prints one JSON line: {episode_id, decisions, stopped, metrics}.
"""
import argparse
import json
import math

import agnav


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--split", default="val_unseen")
    ap.add_argument("--episode", type=int, default=None, help="episode id (default: the first)")
    ap.add_argument("--max-decisions", type=int, default=15)
    ap.add_argument("--size", type=int, default=128, help="view width and height in pixels")
    args = ap.parse_args()

    ds = agnav.Dataset(args.dataset)
    episodes = ds.episodes(args.split)
    ep = next(e for e in episodes if args.episode in (None, e["episode_id"]))
    sim = agnav.Simulator(ds, ep["scene_id"], views=4, width=args.size, height=args.size)
    start = sim.pathfinder.snap_point(ep["start_position"])
    sim.set_agent_state(start, rotation=ep["start_rotation"])
    goal = ep["goals"][0]["position"]
    distance = lambda p: sim.pathfinder.geodesic_distance(p, goal)

    path, moves, actions, stopped, decisions = [start.tolist()], [0], 0, False, 0
    for decisions in range(1, args.max_decisions + 1):
        state = sim.get_agent_state()  # habitat-lab's AgentState
        here, yaw = state.position.tolist(), state.yaw
        if distance(here) < 1.5:
            stopped = True
            break
        obs = sim.get_observations()
        best = None
        for view in range(4):
            for u in (0.2, 0.35, 0.5, 0.65, 0.8):
                for v in (0.6, 0.7, 0.8):
                    plan = sim.query_depth(obs, view, u, v)["preview"]
                    if not plan["execute"] or plan["rho"] <= 0:
                        continue
                    heading = yaw + plan["theta"]
                    target = [here[0] - plan["rho"] * math.sin(heading), here[1],
                              here[2] - plan["rho"] * math.cos(heading)]
                    gain = distance(here) - distance(target)
                    if best is None or gain > best[0]:
                        best = (gain, plan)
        if best is None or best[0] <= 0.1:
            stopped = True
            break
        moved = sim.move_to(best[1]["theta"], best[1]["rho"])
        actions += moved["actions"]
        path += [list(p) for p in moved["path"]]
        moves += [decisions] * len(moved["path"])
    metrics = agnav.score(ep, path, stopped, simulator=sim, moves=moves,
                          actions=actions + (1 if stopped else 0))
    print(json.dumps({"episode_id": ep["episode_id"], "decisions": decisions, "stopped": stopped,
                      "metrics": metrics}))


if __name__ == "__main__":
    main()
