# The oracle policy on the demo's synthetic dataset (`agnav demo` makes it):
# a privileged navmesh-path follower that acts only through query_depth,
# move_to and stop on pixels, so its success rate checks rendering,
# back-projection, the safety check and motion end to end.
dataset: demo-data/dataset
split: val
episodes: all
run_dir: demo-data/runs/oracle
sim: {views: 4, width: 256, height: 256, hfov_deg: 90, max_decisions: 25, max_actions: 500}
harness: {step_m: 0.25, rho_max_m: 3.0, margin_m: 0.5, body_min_m: 0.1, body_max_m: 1.5,
          agent_radius_m: 0.1, max_turns_per_step: 8}
policy: {type: oracle}
metrics: {protocol: vlnce, success_distance_m: 3.0}
