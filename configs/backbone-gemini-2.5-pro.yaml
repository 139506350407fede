# Table 4 (VLM backbone): Gemini 2.5 Pro through Gemini's OpenAI-compatible endpoint.
#   export GEMINI_API_KEY=...
#   agnav run configs/backbone-gemini-2.5-pro.yaml
base: agenticnav.yaml
run_dir: runs/backbone-gemini-2.5-pro
policy:
  model: gemini-2.5-pro
  base_url: https://generativelanguage.googleapis.com/v1beta/openai
  api_key_env: GEMINI_API_KEY
