# PPLC: the paper-scale run on the embedded dredger (12 h of 1 Hz logs).
# Validated against workflow/schemas/config.schema.yaml at start-up; unknown
# keys are rejected. Every key is documented in the schema.
results: results
experiment: pplc
seed: 0

# `plant` simulates logs with the embedded dredger. For your own logs, replace
# it with a mapping (see README, "Your own logs"):
# data:
#   path: /path/to/logs.csv           # CSV or Parquet
#   timestamp: time                   # timestamp column
#   target: slurry_cv_pct             # slurry concentration
#   action: swing_speed_m_min         # swing-speed setpoint (or measured speed)
#   safety:                           # the five safety concerns
#     density: mixture_density_t_m3
#     cutter_current: cutter_motor_current_a
#     pump_current: ladder_pump_motor_current_a
#     vacuum: suction_vacuum_kpa
#     velocity: flow_velocity_m_s
data: plant

simulate:
  hours: 12
  seed: 0

plant: {}

ingest:
  max_interp_s: 30
  min_segment_s: 120
  hampel_half_window: 5
  hampel_n_sigma: 5.0
  hampel_min_share: 0.1
  stuck_run_s: 120
  max_nan_fraction: 0.01

window: 7
train_fraction: 0.8

screen:
  pearson_threshold: 0.25
  mic_threshold: 0.25
  mic_alpha: 0.6
  mic_c: 15
  mic_backend: pplc
  max_drift: 1.0
  groups: 4   # MIC in 4 jobs (screen-mic), merged by the screen
  threads: 2

# The defaults: 14-element codes, the target and the safety channels weighted 5× in eq. 8 (the source:
# 7-element codes, plain loss, `{code_dim: 7, focus_weight: 1, tail_weight: 0}`): on the default logs
# 14 meets the held-out mean R² and reward-channel R² criteria with a margin, 13 only just (docs/fidelity.md).
sdae: {}

som: {}

# The safety-aware reward (source §4.3.2, eq. 14-19). The tendency term is signed (r^j = d_prev -
# d_next): the source's one-sided eq. 17 pays the most to a policy that stops dredging
# (docs/reward.md); `tendency: one_sided` restores it.
reward:
  tendency: signed

dynamics:
  archs: [improved, conventional]
  threads: 2
  epochs: 15
  ensemble: 5

# TD3 and DDPG (source §4.4): Table 4's defaults (1,000 episodes of 500 steps, batch 32,
# actor lr 0.001, critic lr 0.002, gamma 0.99, tau 0.001, delay 5, hidden 64-64), three seeds.
agents:
  seeds: [0, 1, 2]
  threads: 1
  # by default the learned world's state is kept within its training range (`bounded`; the source:
  # false): a world of 14-element codes drifts out of it under exploration (docs/fidelity.md); the evaluation
  # judges the agents in the same world

# Offline RL baselines (docs/offline.md): d3rlpy's TD3+BC and IQL with their published defaults,
# trained on the logged transitions only (the observation, action and reward of the learned env).
offline:
  algos: [td3bc, iql]
  seeds: [0, 1, 2]
  gradient_steps: 2000

# The PI loop with overriding limits, the non-learning baseline: a FOPDT model identified
# on the training split, SIMC tuning (pplc/controller/pi.py).
pi: {}

# Evaluation (source §5.3, and on the plant beyond it; docs/evaluation.md): the operator,
# the PI loop, DDPG, TD3 and the offline baselines from the same held-out starts, 500 s on the
# learned model, 500 s and 1 h on the plant, and the step responses that tell how far the model
# holds. One job per controller, each on `threads` cores (on 2 cores they run beside TD3).
evaluate:
  starts: 20
  threads: 1
  horizon_s: 500
  long_horizon_s: 3600
