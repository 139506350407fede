# Table 3 (tool ablation, GPT-5.5): w/o Depth Tool; depth images as input.
#   agnav run configs/ablation-depth-images.yaml
base: agenticnav.yaml
run_dir: runs/ablation-depth-images
harness:
  tools: [recall, move_to, stop]
  depth_images: true              # depth views in the prompt
