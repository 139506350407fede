# Table 3 (tool ablation, GPT-5.5): w/o Recall Tool; map image only.
#   agnav run configs/ablation-map-only.yaml
base: agenticnav.yaml
run_dir: runs/ablation-map-only
harness:
  tools: [query_depth, move_to, stop]
