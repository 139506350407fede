# The 12-view variant (SmartWay's setting), GPT-5.5.
#   agnav run configs/views-12.yaml
base: agenticnav.yaml
run_dir: runs/views-12
sim:
  views: 12
