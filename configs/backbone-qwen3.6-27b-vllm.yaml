# Table 4 (VLM backbone): Qwen3.6-27B served locally by vLLM
# (vllm serve ... --enable-auto-tool-choice --tool-call-parser hermes).
#   agnav run configs/backbone-qwen3.6-27b-vllm.yaml
base: agenticnav.yaml
run_dir: runs/backbone-qwen3.6-27b-vllm
policy:
  model: Qwen/Qwen3.6-27B
  max_tokens: 8192                # within the server's --max-model-len with the prompt
  max_tokens_field: max_tokens
  base_url: http://localhost:8000/v1
  api_key_env: ''                 # a local server: no key
  requests_per_minute: 0
  price: {input_per_mtok: 0, cached_input_per_mtok: 0, output_per_mtok: 0}
