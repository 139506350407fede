# The random policy (the paper's Random row) on the demo dataset.
dataset: demo-data/dataset
split: val
episodes: all
run_dir: demo-data/runs/random
sim: {views: 4, width: 256, height: 256, hfov_deg: 90, max_decisions: 25, max_actions: 500}
harness: {step_m: 0.25, rho_max_m: 3.0, margin_m: 0.5, body_min_m: 0.1, body_max_m: 1.5,
          agent_radius_m: 0.1, max_turns_per_step: 8}
policy: {type: random, seed: 1, stop_probability: 0.1}
metrics: {protocol: vlnce, success_distance_m: 3.0}
