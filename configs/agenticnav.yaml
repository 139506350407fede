# AgenticNav on R2R-CE val_unseen, GPT-5.5 through OpenAI's Chat Completions:
# the paper's main row. The variant configs (ablation-*, backbone-*, views-*)
# name this file as their `base` and state only what differs.
#
#   export OPENAI_API_KEY=...        # read from the environment, never stored
#   agnav run configs/agenticnav.yaml
#   agnav run configs/agenticnav.yaml --plan --print-config   # the config as read
#
# Every key can be overridden: --set policy.model=gpt-5.5-mini. An unknown
# key is an error. Ingest the data first (README, "Ingesting Matterport3D").
dataset: data/r2r                 # dataset directory (dataset.sqlite + scenes/)
split: val_unseen
# The protocol's 100 episodes (Open-Nav, SmartWay, EvoNav, AgenticNav), built
# into agnav; `all` runs the whole split (1,839 episodes of val_unseen).
episodes: r2r-ce-val-unseen-100
run_dir: runs/agenticnav-gpt55    # run.sqlite (+ responses.sqlite) go here; reuse = resume

sim:
  views: 4                        # N views at 360k/N degrees to the left
  width: 512
  height: 512
  hfov_deg: 90
  camera_height_m: 1.25
  max_decisions: 25               # decision steps per episode
  max_actions: 500                # VLN-CE's low-level action limit
  max_snap_m: 0.5                 # start poses farther from the navmesh are refused

harness:
  tools: [query_depth, recall, move_to, stop]
  images: true                    # RGB views in the prompt
  depth_images: false             # depth views in the prompt (an ablation)
  map_image: true                 # the map image B_t
  action: pixel                   # pixel: move_to(view, u, v) | candidates (Table 3 waypoint row)
  max_turns_per_step: 8           # model turns per decision step
  step_m: 0.25                    # Delta
  rho_max_m: 3.0                  # longest move_to
  margin_m: 0.5                   # stop this short of the target
  body_min_m: 0.1                 # obstacle band above the floor for the safety check
  body_max_m: 1.5
  agent_radius_m: 0.1
  jpeg_quality: 90
  # image_detail: low             # image_url.detail (auto | low | high); unset: not sent
  # prompt_dir: my-prompts        # edited copies of agent/prompts/*.txt

policy:
  type: openai
  model: gpt-5.5
  # No temperature or top_p: OpenAI's reasoning models (GPT-5 family,
  # o-series) refuse any but the default. Reasoning tokens count against
  # max_completion_tokens, so the budget leaves room for thought before the
  # tool call.
  max_tokens: 16384
  max_tokens_field: max_completion_tokens
  # reasoning_effort: medium      # none | minimal | low | medium | high | xhigh; unset: not sent
  tool_choice: required
  parallel_tool_calls: true
  # Transport: changing these resumes the run (they are not its identity).
  base_url: https://api.openai.com/v1
  api_key_env: OPENAI_API_KEY
  timeout_s: 600                  # per attempt: a reasoning model may think for minutes
  connect_timeout_s: 10           # the TCP and TLS handshakes alone
  max_retries: 6
  outage_wait_s: 1800             # an outage is waited out this long, then exit 7 (rerun to resume)
  requests_per_minute: 60         # the whole run's: n shards take 1/n each (limits_per: run)
  tokens_per_minute: 0            # 0 = no limit
  price:                          # USD per million tokens (check your provider's page)
    input_per_mtok: 1.25
    cached_input_per_mtok: 0.125
    output_per_mtok: 10.0

jobs:
  # auto: as many episodes in flight as the rate limits above can use, from
  # the latency measured (about 10 s a request: ~12 at 60 a minute), at most
  # max_parallel; an integer fixes it (--parallel K overrides).
  parallel: auto
  max_parallel: 32

cache:
  # path: cache/responses.sqlite  # default: <run_dir>/responses.sqlite
  mode: read-write                # read-write | replay | refresh | off

nav:
  query: habitat                  # habitat-sim's PathFinder, query for query | large (bigger budgets)
  allow_sliding: true             # R2R-CE slides along walls (RxR-CE: false)

metrics:
  protocol: vlnce
  success_distance_m: 3.0
