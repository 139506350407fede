# The 1-view variant (the real-world table's AgenticNav row), GPT-5.5.
#   agnav run configs/views-1.yaml
base: agenticnav.yaml
run_dir: runs/views-1
sim:
  views: 1
