# Table 3 (tool ablation, GPT-5.5): w/o agentic memory (no recall, no map image).
#   agnav run configs/ablation-no-memory.yaml
base: agenticnav.yaml
run_dir: runs/ablation-no-memory
harness:
  tools: [query_depth, move_to, stop]
  map_image: false
