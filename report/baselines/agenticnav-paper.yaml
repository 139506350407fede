# Published numbers of the AgenticNav paper (shared/paper/agenticnav.tex), R2R-CE
# val_unseen, the 100 zero-shot episodes. SR, SPL, OSR, nDTW in percent, NE in
# metres; "-" in the paper is left out. `agnav report --baselines` adds them as
# reference rows; every row names its source.
#
# Row keys: table (main | ablation | backbone), label, source, group (optional
# heading), depth_input / trained_modules / episodic_zero_shot (main table),
# and the metrics.
rows:
  # Table 1: R2R-CE val_unseen comparison.
  - {table: main, group: VLN-CE with supervised learning, label: CMA, source: "AgenticNav Table 1 (Hong et al. 2022)", depth_input: true, trained_modules: true, episodic_zero_shot: false, SR: 37, SPL: 32.17, OSR: 45, nDTW: 50.77, NE: 6.92}
  - {table: main, group: VLN-CE with supervised learning, label: RecBERT, source: "AgenticNav Table 1 (Hong et al. 2022)", depth_input: true, trained_modules: true, episodic_zero_shot: false, SR: 48, SPL: 43.22, OSR: 57, nDTW: 54.81, NE: 5.8}
  - {table: main, group: VLN-CE with supervised learning, label: BEVBert, source: "AgenticNav Table 1 (An et al. 2023)", depth_input: true, trained_modules: true, episodic_zero_shot: false, SR: 60, SPL: 53.41, OSR: 64, nDTW: 61.40, NE: 5.13}
  - {table: main, group: VLN-CE with supervised learning, label: ETPNav, source: "AgenticNav Table 1 (An et al. 2023)", depth_input: true, trained_modules: true, episodic_zero_shot: false, SR: 58, SPL: 52.19, OSR: 63, nDTW: 61.16, NE: 5.16}
  - {table: main, group: Zero-shot VLN-CE, label: Random, source: "AgenticNav Table 1", SR: 2, SPL: 1.50, OSR: 12, nDTW: 34.08, NE: 8.63}
  - {table: main, group: Zero-shot VLN-CE, label: LXMERT, source: "AgenticNav Table 1 (Hong et al. 2022)", depth_input: true, trained_modules: true, episodic_zero_shot: true, SR: 2, SPL: 1.87, OSR: 22, nDTW: 18.73, NE: 10.48}
  - {table: main, group: Zero-shot VLN-CE, label: "MapGPT-CE-GPT4o (extra signals)", source: "AgenticNav Table 1 (Chen et al. 2024; Shi et al. 2025)", depth_input: false, trained_modules: false, episodic_zero_shot: true, SR: 7, SPL: 5.04, OSR: 21, NE: 8.16}
  - {table: main, group: Zero-shot VLN-CE, label: "DiscussNav-GPT4 (extra signals)", source: "AgenticNav Table 1 (Long et al. 2024; Shi et al. 2025)", depth_input: false, trained_modules: true, episodic_zero_shot: true, SR: 11, SPL: 10.51, OSR: 15, nDTW: 42.87, NE: 7.77}
  - {table: main, group: Zero-shot VLN-CE, label: "NavGPT-CE-GPT4 (extra signals)", source: "AgenticNav Table 1 (Zhou et al. 2024; Dai et al. 2026)", depth_input: true, trained_modules: true, episodic_zero_shot: true, SR: 16.30, SPL: 10.20, OSR: 26.9, NE: 8.37}
  - {table: main, group: Zero-shot VLN-CE, label: Open-Nav-GPT4, source: "AgenticNav Table 1 (Qiao et al. 2025)", depth_input: true, trained_modules: true, episodic_zero_shot: true, SR: 19, SPL: 16.10, OSR: 23, nDTW: 45.79, NE: 6.70}
  - {table: main, group: Zero-shot VLN-CE, label: Open-Nav-Gemini-2.5-pro, source: "AgenticNav Table 1 (Qiao et al. 2025; Dai et al. 2026)", depth_input: true, trained_modules: true, episodic_zero_shot: true, SR: 23, SPL: 19.90, OSR: 30, nDTW: 49.51, NE: 7.28}
  - {table: main, group: Zero-shot VLN-CE, label: "Open-Nav-Gemini-3-Flash (reproduced)", source: "AgenticNav Table 1 (the authors' reproduction)", depth_input: true, trained_modules: true, episodic_zero_shot: true, SR: 32, SPL: 27.65, OSR: 42, nDTW: 54.82, NE: 6.42}
  - {table: main, group: Zero-shot VLN-CE, label: "EvoNav-Gemini-2.5-pro (not episodic)", source: "AgenticNav Table 1 (Dai et al. 2026)", depth_input: true, trained_modules: true, episodic_zero_shot: false, SR: 43, SPL: 37.77, OSR: 51, nDTW: 62.38, NE: 5.04}
  - {table: main, group: Zero-shot VLN-CE, label: "SmartWay-GPT-5.5 (reproduced)", source: "AgenticNav Table 1 (the authors' reproduction)", depth_input: true, trained_modules: true, episodic_zero_shot: true, SR: 44, SPL: 35.04, OSR: 60, nDTW: 58.64, NE: 5.16}
  - {table: main, group: Zero-shot VLN-CE, label: AgenticNav-Gemini-2.5-pro (paper), source: "AgenticNav Table 1", depth_input: true, trained_modules: false, episodic_zero_shot: true, SR: 49, SPL: 33.20, OSR: 63, nDTW: 48.73, NE: 5.91}
  - {table: main, group: Zero-shot VLN-CE, label: AgenticNav-GPT-5.5 (paper), source: "AgenticNav Table 1", depth_input: true, trained_modules: false, episodic_zero_shot: true, SR: 55, SPL: 48.41, OSR: 65, nDTW: 63.41, NE: 5.19}
  # Table 3: tool ablation, GPT-5.5.
  - {table: ablation, label: full (paper), source: "AgenticNav Table 3", SR: 55, SPL: 48.41, OSR: 65, nDTW: 63.41, NE: 5.19}
  - {table: ablation, label: "w/o Action Tool; waypoint predictor instead (paper)", source: "AgenticNav Table 3", SR: 50, SPL: 43.99, OSR: 59, nDTW: 61.46, NE: 5.09}
  - {table: ablation, label: w/o Depth Tool (paper), source: "AgenticNav Table 3", SR: 42, SPL: 37.82, OSR: 50, nDTW: 55.57, NE: 5.37}
  - {table: ablation, label: "w/o Depth Tool; depth images as input (paper)", source: "AgenticNav Table 3", SR: 53, SPL: 46.74, OSR: 60, nDTW: 63.17, NE: 5.06}
  - {table: ablation, label: w/o agentic memory (paper), source: "AgenticNav Table 3", SR: 41, SPL: 33.82, OSR: 55, nDTW: 48.34, NE: 6.28}
  - {table: ablation, label: "w/o Recall Tool; map image only (paper)", source: "AgenticNav Table 3", SR: 51, SPL: 44.28, OSR: 61, nDTW: 59.62, NE: 5.18}
  # Table 4: VLM backbone.
  - {table: backbone, label: GPT-5.5 (paper), source: "AgenticNav Table 4", SR: 55, SPL: 48.41, OSR: 65, nDTW: 63.41, NE: 5.19}
  - {table: backbone, label: Gemini-2.5-Pro (paper), source: "AgenticNav Table 4", SR: 49, SPL: 33.20, OSR: 63, nDTW: 48.73, NE: 5.91}
  - {table: backbone, label: Gemini-3-Flash (paper), source: "AgenticNav Table 4", SR: 54, SPL: 43.35, OSR: 64, nDTW: 61.30, NE: 6.39}
  - {table: backbone, label: MiMo-V2.5 (paper), source: "AgenticNav Table 4", SR: 34, SPL: 23.76, OSR: 50, nDTW: 55.43, NE: 6.58}
  - {table: backbone, label: Qwen3.6-27B (paper), source: "AgenticNav Table 4", SR: 35, SPL: 21.08, OSR: 64, nDTW: 53.65, NE: 6.88}
