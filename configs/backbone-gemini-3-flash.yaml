# Table 4 (VLM backbone): Gemini 3 Flash through Gemini's OpenAI-compatible endpoint.
#   export GEMINI_API_KEY=...
#   agnav run configs/backbone-gemini-3-flash.yaml
base: agenticnav.yaml
run_dir: runs/backbone-gemini-3-flash
policy:
  model: gemini-3-flash-preview   # the API's model id (Gemini 3 Flash is served as a preview)
  base_url: https://generativelanguage.googleapis.com/v1beta/openai
  api_key_env: GEMINI_API_KEY
  # Google's published paid-tier price for gemini-3-flash-preview, text and
  # image input (as of 2026-07): cached input $0.05. Check
  # https://ai.google.dev/gemini-api/docs/pricing.
  price: {input_per_mtok: 0.50, cached_input_per_mtok: 0.05, output_per_mtok: 3.0}
