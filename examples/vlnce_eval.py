#!/usr/bin/env python3
"""habitat-lab's VLN-CE evaluation loop, on agnav: the shape a VLN-CE harness
already has, with `agnav.vlnce.Env` in place of habitat's.

    PYTHONPATH=build/python python3 examples/vlnce_eval.py DATASET [--split val_unseen]
        [--agent gt|random] [--seed 0] [--out predictions.json]

`gt` follows each episode's ground-truth actions (needs the *_gt.json.gz
ingested), `random` is VLN-CE's random agent (a uniform action, STOP with
probability 1/25 after its first action). Prints each metric's mean over the
episodes, as `agnav rescore` does; `--out` writes the trajectories in
VLN-CE's inference format (`agnav import trajectories` reads it).
"""
import argparse
import json
import random

import agnav

METRICS = ["distance_to_goal", "success", "oracle_success", "spl", "ndtw", "sdtw",
           "path_length", "steps_taken", "collisions"]


class GtFollower:
    def __init__(self, gt_actions):
        self.actions = {k: list(v) for k, v in gt_actions.items()}

    def reset(self, episode):
        self.todo = list(self.actions[episode.episode_id]) or [agnav.vlnce.STOP]

    def act(self, observations):
        return self.todo.pop(0) if self.todo else agnav.vlnce.STOP


class RandomAgent:
    def __init__(self, seed):
        self.rng = random.Random(seed)

    def reset(self, episode):
        self.steps = 0

    def act(self, observations):
        self.steps += 1
        if self.steps > 1 and self.rng.random() < 1 / 25:
            return agnav.vlnce.STOP
        return self.rng.choice([agnav.vlnce.MOVE_FORWARD, agnav.vlnce.TURN_LEFT,
                                agnav.vlnce.TURN_RIGHT])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dataset")
    ap.add_argument("--split", default="val_unseen")
    ap.add_argument("--agent", choices=["gt", "random"], default="gt")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", help="write the trajectories (VLN-CE's inference format)")
    args = ap.parse_args()

    ds = agnav.Dataset(args.dataset)
    env = agnav.vlnce.Env(ds, args.split)
    if args.agent == "gt":
        agent = GtFollower({str(e["episode_id"]): e["gt"]["actions"]
                            for e in ds.episodes(args.split) if "gt" in e})
    else:
        agent = RandomAgent(args.seed)

    per_episode, predictions = {}, {}
    for _ in range(len(env.episodes)):
        observations = env.reset()
        agent.reset(env.current_episode)
        while not env.episode_over:
            observations = env.step(agent.act(observations))
        per_episode[env.current_episode.episode_id] = env.get_metrics()
        predictions[env.current_episode.episode_id] = env.trajectory()

    n = len(per_episode)
    # collisions is habitat-lab's {count, is_collision}: the mean count.
    value = lambda m, k: m[k]["count"] if k == "collisions" else m[k]  # noqa: E731
    aggregate = {k: sum(value(m, k) for m in per_episode.values()) / n for k in METRICS}
    print(f"{args.agent} agent on {args.split}: {n} episodes")
    for name, key in [("NE", "distance_to_goal"), ("SR", "success"), ("OSR", "oracle_success"),
                      ("SPL", "spl"), ("nDTW", "ndtw"), ("SDTW", "sdtw"), ("TL", "path_length"),
                      ("steps", "steps_taken")]:
        print(f"  {name:<10} {aggregate[key]:.3f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(predictions, f)
    print(json.dumps({"episodes": n, "aggregate": aggregate}))


if __name__ == "__main__":
    main()
