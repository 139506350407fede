# Table 4 (VLM backbone): MiMo-V2.5 served locally by vLLM (OpenAI-compatible).
#   agnav run configs/backbone-mimo-v2.5-vllm.yaml
base: agenticnav.yaml
run_dir: runs/backbone-mimo-v2.5-vllm
policy:
  model: XiaomiMiMo/MiMo-V2.5
  max_tokens: 8192                # within the server's --max-model-len with the prompt
  max_tokens_field: max_tokens
  base_url: http://localhost:8000/v1
  api_key_env: ''                 # a local server: no key
  requests_per_minute: 0
  price: {input_per_mtok: 0, cached_input_per_mtok: 0, output_per_mtok: 0}
