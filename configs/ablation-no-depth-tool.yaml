# Table 3 (tool ablation, GPT-5.5): w/o Depth Tool.
#   agnav run configs/ablation-no-depth-tool.yaml
base: agenticnav.yaml
run_dir: runs/ablation-no-depth-tool
harness:
  tools: [recall, move_to, stop]
