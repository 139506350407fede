# Table 4 (VLM backbone): Gemini 3 Flash through Gemini's OpenAI-compatible endpoint.
#   export GEMINI_API_KEY=...
#   agnav run configs/backbone-gemini-3-flash.yaml
base: agenticnav.yaml
run_dir: runs/backbone-gemini-3-flash
policy:
  model: gemini-3-flash
  base_url: https://generativelanguage.googleapis.com/v1beta/openai
  api_key_env: GEMINI_API_KEY
