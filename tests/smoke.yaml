# Tiny-data configuration: the same DAG on 1 h of logs, under results/smoke/.
results: results/smoke
experiment: pplc-smoke
seed: 0
data: plant
simulate:
  hours: 1
  seed: 0
plant: {}
ingest:
  max_interp_s: 30
  min_segment_s: 60
window: 7
train_fraction: 0.8
screen:
  threads: 2
sdae:
  pretrain_epochs: 2
  finetune_epochs: 5
dynamics:
  epochs: 1
  ensemble: 2
  rollout_starts: 20
  horizons: [10, 60]
  limit_starts: 50
agents:
  seeds: [0, 1]
  episodes: 3
  episode_steps: 60
  warmup_steps: 60
  buffer_size: 1000
  eval_starts: 3
  checkpoint_every: 2
  log_every: 1
offline:
  seeds: [0]
  gradient_steps: 20
  log_interval: 10
evaluate:
  starts: 3
  horizon_s: 100
  long_horizon_s: 200
  step_holds_s: [20, 60]
forecast:
  memory_candidates_s: [60, 120, 240]
  leads_s: [30, 60]
