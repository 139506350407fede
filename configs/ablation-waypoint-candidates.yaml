# Table 3 (tool ablation, GPT-5.5): w/o Action Tool; a waypoint predictor instead.
# agnav's stand-in is geometric, not learned (DESIGN.md section 4): a
# free-space proposer over the depth views offers up to 5 moves, numbered on
# the views, and the model picks one with move_to_candidate.
#   agnav run configs/ablation-waypoint-candidates.yaml
base: agenticnav.yaml
run_dir: runs/ablation-waypoint-candidates
harness:
  action: candidates              # move_to in `tools` stands for move_to_candidate
  max_candidates: 5               # like the CWP predictor's at most 5 peaks
  candidate_bin_deg: 3            # azimuth bins
  candidate_nms_deg: 15           # candidates at least this far apart
