# Table 4 (VLM backbone): Gemini 2.5 Pro through Gemini's OpenAI-compatible endpoint.
#   export GEMINI_API_KEY=...
#   agnav run configs/backbone-gemini-2.5-pro.yaml
base: agenticnav.yaml
run_dir: runs/backbone-gemini-2.5-pro
policy:
  model: gemini-2.5-pro
  base_url: https://generativelanguage.googleapis.com/v1beta/openai
  api_key_env: GEMINI_API_KEY
  # Google's published paid-tier price for gemini-2.5-pro, prompts up to
  # 200k tokens (as of 2025; longer prompts cost $2.50 / $15): cached input
  # is billed at 25% of input. Check https://ai.google.dev/gemini-api/docs/pricing.
  price: {input_per_mtok: 1.25, cached_input_per_mtok: 0.3125, output_per_mtok: 10.0}
