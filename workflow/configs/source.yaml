# The source study's own configuration (Wei et al.), run whole under its own results root:
#   snakemake --cores 2 --configfile config.yaml workflow/configs/source.yaml
# Over config.yaml it restores what PPLC changed: 7-element codes (code_dim 7) with the plain
# eq. 8 loss (no focus or tail weight), the one-sided eq. 17 tendency and eq. 16's top-decile goal,
# the learned world unbounded, Table 4's agents (gamma 0.99 at 1 Hz, 500-step episodes), and no
# predictive guard.
results: results/source
experiment: pplc-source
sdae:
  code_dim: 7
  focus_weight: 1
  tail_weight: 0
reward:
  tendency: one_sided
  goal: top_quantile
agents:
  bounded: false
  gamma: 0.99
  episodes: 1000
  episode_steps: 500
  batch_size: 32
  actor_lr: 0.001
  critic_lr: 0.002
  tau: 0.001
  hidden: [64, 64]
evaluate:
  guarded: []
