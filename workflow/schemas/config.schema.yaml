# JSON schema (draft 2020-12) of config.yaml. GENERATED from the stages' Params
# dataclasses (pplc/params.py, pplc/config.py): do not edit; regenerate with
#   python -m pplc.config
# (tests/test_config.py checks that this file and the dataclasses agree).
$schema: https://json-schema.org/draft/2020-12/schema
description: Configuration of a PPLC run (config.yaml). Unknown keys are rejected.
type: object
additionalProperties: false
properties:
  results:
    type: string
    minLength: 1
    default: results
    description: Output root; every stage writes under it, MLflow's sqlite store too.
  experiment:
    type: string
    minLength: 1
    default: pplc
    description: MLflow experiment name.
  seed:
    type: integer
    minimum: 0
    default: 0
    description: Seed of every learning stage.
  data:
    description: '`plant` simulates logs with the embedded dredger; a mapping names a user''s log file
      and the roles of its channels.'
    default: plant
    oneOf:
    - type: string
      enum:
      - plant
    - type: object
      additionalProperties: false
      required:
      - path
      - timestamp
      - target
      - action
      - safety
      properties:
        path:
          type: string
          minLength: 1
          description: CSV or Parquet file of monitoring logs.
        timestamp:
          type: string
          minLength: 1
          description: Timestamp column.
        target:
          type: string
          minLength: 1
          description: Slurry concentration channel (the target).
        action:
          type: string
          minLength: 1
          description: Swing-speed channel (the action).
        channels:
          type: string
          description: Optional channel table CSV (name, unit, alarm_low, alarm_high, ...).
        safety:
          type: object
          additionalProperties: false
          required:
          - density
          - cutter_current
          - pump_current
          - vacuum
          - velocity
          properties:
            density:
              type: string
              minLength: 1
            cutter_current:
              type: string
              minLength: 1
            pump_current:
              type: string
              minLength: 1
            vacuum:
              type: string
              minLength: 1
            velocity:
              type: string
              minLength: 1
  simulate:
    type: object
    description: Simulated logs of the embedded dredger.
    additionalProperties: false
    default: {}
    properties:
      hours:
        type: number
        maximum: 240
        exclusiveMinimum: 0
        default: 12.0
        description: Length of the simulated logs in hours (1 Hz).
      seed:
        type: integer
        minimum: 0
        default: 0
        description: Seed of the plant (soil fields, operator, sensors).
  plant:
    $ref: plant.schema.yaml
  ingest:
    type: object
    description: Cleaning of the raw monitoring logs (source §5.1).
    additionalProperties: false
    default: {}
    properties:
      max_interp_s:
        type: integer
        minimum: 0
        maximum: 3600
        default: 30
        description: NaN gaps up to this many seconds are interpolated; longer ones cut the series.
      min_segment_s:
        type: integer
        minimum: 1
        default: 120
        description: Segments shorter than this after cutting are dropped.
      hampel_half_window:
        type: integer
        minimum: 1
        maximum: 600
        default: 5
        description: Half window (samples) of the Hampel spike filter.
      hampel_n_sigma:
        type: number
        exclusiveMinimum: 0
        default: 5.0
        description: A sample further than this many robust sigmas from the rolling median is a spike.
      hampel_min_share:
        type: number
        minimum: 0
        maximum: 1
        default: 0.1
        description: '...and further than this share of the channel''s 1-99 % range: small moves of quantised
          or stepped signals are not spikes.'
      stuck_run_s:
        type: integer
        minimum: 2
        default: 120
        description: A run of identical values this long in a channel that otherwise changes most seconds
          is a stuck sensor; it is masked and repaired like a gap.
      max_nan_fraction:
        type: number
        minimum: 0
        maximum: 1
        default: 0.01
        description: A non-role channel still missing more than this share of seconds after repair is
          dropped instead of cutting that many rows out of every channel.
  window:
    type: integer
    minimum: 1
    maximum: 600
    default: 7
    description: 'History length: the dynamics model''s input is a window of this many codes, one per
      second (source Fig. 5).'
  train_fraction:
    type: number
    exclusiveMinimum: 0
    exclusiveMaximum: 1
    default: 0.8
    description: Chronological split; the first share of rows trains, the rest is held out (decided by
      ingest).
  screen:
    type: object
    description: Pearson + MIC screening of channels against the target (source §3.1.1).
    additionalProperties: false
    default: {}
    properties:
      mic_alpha:
        type: number
        maximum: 1
        exclusiveMinimum: 0
        default: 0.6
        description: Grid bound B = n^alpha (source setting 0.6).
      mic_c:
        type: integer
        minimum: 1
        default: 15
        description: Clumps factor c of ApproxMaxMI (source setting 15).
      mic_backend:
        type: string
        enum:
        - pplc
        - minepy
        default: pplc
        description: pplc.mic (exact, faster) or the minepy reference.
      groups:
        type: integer
        minimum: 1
        default: 4
        description: 'Groups of candidate channels whose MIC runs as separate jobs (screen-mic), merged
          by the screen: on a cluster they spread over nodes; the values do not depend on it.'
      pearson_threshold:
        type: number
        minimum: 0
        maximum: 1
        default: 0.25
        description: Keep a channel when |Pearson r| (eq. 2) reaches this.
      mic_threshold:
        type: number
        minimum: 0
        maximum: 1
        default: 0.25
        description: Keep a channel when its MIC (eq. 4) reaches this.
      max_drift:
        type:
        - number
        - 'null'
        exclusiveMinimum: 0
        default: 1.0
        description: 'Beyond the source: reject channels whose block means over the training part vary
          more than this times their within-block std (slow wander: GPS, setpoints); null keeps them.'
      threads:
        type: integer
        minimum: 1
        default: 2
        description: Cores the MIC computation uses (the rule's threads).
  sdae:
    type: object
    description: Stacked denoising autoencoder (source §3.1.2, Table 1).
    additionalProperties: false
    default: {}
    properties:
      hidden:
        type: array
        items:
          type: integer
          minimum: 1
        minItems: 1
        default:
        - 64
        - 32
        description: Widths of the hidden layers of the encoder (mirrored in the decoder).
      code_dim:
        type: integer
        minimum: 1
        default: 14
        description: 'Elements of one code (the feature vector; 7 in the source): on the default logs
          13 meets the held-out R² criteria only just and 14 with a margin (docs/fidelity.md).'
      noise_std:
        type: number
        minimum: 0
        default: 0.1
        description: Gaussian corruption (standardised units) of the denoising training.
      mask_fraction:
        type: number
        minimum: 0
        maximum: 1
        default: 0.05
        description: Share of inputs zeroed (masking corruption) in the denoising training.
      pretrain_epochs:
        type: integer
        minimum: 0
        default: 10
        description: Epochs of greedy layer-wise pre-training per layer.
      finetune_epochs:
        type: integer
        minimum: 1
        default: 100
        description: Epochs of end-to-end fine-tuning.
      batch_size:
        type: integer
        minimum: 1
        default: 256
        description: Mini-batch size.
      lr:
        type: number
        exclusiveMinimum: 0
        default: 0.003
        description: Adam learning rate.
      weight_decay:
        type: number
        minimum: 0
        default: 1.0e-06
        description: Adam's L2 penalty.
      focus_weight:
        type: number
        exclusiveMinimum: 0
        default: 5.0
        description: 'Weight in eq. 8 of the target and the reward''s five safety channels, the others
          1 (1: the source''s plain loss).'
      tail_weight:
        type: number
        minimum: 0
        default: 5.0
        description: 'Extra weight in eq. 8 of training rows near a safety limit (see tail_band; 0: none);
          with the reward spec only.'
      tail_band:
        type: number
        maximum: 1
        exclusiveMinimum: 0
        default: 0.8
        description: A row is near a limit when some safety channel is beyond this share of the way from
          its training mean to its threshold.
      carry_focus:
        type: boolean
        default: false
        description: 'Carry the target and the reward''s five safety channels beside the code as explicit
          state (standardised, unchanged): the dynamics model predicts them and the reward reads them
          with no decoding; the code then has code_dim + 6 elements (false: the source''s code).'
      line_memory:
        type: boolean
        default: false
        description: 'Add the line memory to the learned world''s state: the target concentration''s exponential
          mean over the line''s time constant, read from the logs (pplc.line_memory; false: the source''s
          state, the code alone).'
      threads:
        type: integer
        minimum: 1
        default: 2
        description: Torch threads (the rule's threads).
  som:
    type: object
    description: Self-organising map over the selected channels (source §4.3.1, eq. 11-13, Table 3).
    additionalProperties: false
    default: {}
    properties:
      rows:
        type: integer
        minimum: 2
        default: 12
        description: Grid height (nodes).
      cols:
        type: integer
        minimum: 2
        default: 12
        description: Grid width (nodes).
      sigma:
        type: number
        exclusiveMinimum: 0
        default: 3.0
        description: Initial Gaussian neighbourhood radius in nodes (eq. 12).
      learning_rate:
        type: number
        exclusiveMinimum: 0
        default: 0.5
        description: Initial learning rate (eq. 13).
      iterations:
        type: integer
        minimum: 1
        default: 20000
        description: Single-sample updates.
      decay_function:
        type: string
        enum:
        - asymptotic_decay
        - inverse_decay_to_zero
        - linear_decay_to_zero
        default: asymptotic_decay
        description: MiniSom's decay of learning rate and radius.
      normalization:
        type: string
        enum:
        - zscore
        - minmax
        default: zscore
        description: Per-channel scaling from training rows.
      max_rows:
        type: integer
        minimum: 10
        default: 20000
        description: Training rows used at most (seeded subsample).
      top_k:
        type: integer
        minimum: 1
        default: 7
        description: Channels shown in planes.png and logged as metrics.
  reward:
    type: object
    description: The safety-aware reward (source §4.3.2, eq. 14-19).
    additionalProperties: false
    default: {}
    properties:
      confidence:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.95
        description: Gaussian confidence level of the safety thresholds (never beyond the alarms).
      goal_quantile:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.9
        description: Goal rows are safe rows with concentration at or above this quantile.
      min_goal_rows:
        type: integer
        minimum: 1
        default: 10
        description: Fewer safe goal rows than this fall back to all top rows.
      goal:
        type: string
        enum:
        - top_quantile
        - holdable
        default: top_quantile
        description: 'Goal rows of eq. 16: ''top_quantile'' is the source''s (safe rows at or above goal_quantile);
          ''holdable'' the safe rows near the highest concentration whose trailing mean, over the line''s
          memory, the logs predict to keep the flow velocity at or above its threshold plus a margin (docs/reward.md).'
      goal_windows_s:
        type: array
        items:
          type: integer
          minimum: 1
        minItems: 1
        uniqueItems: true
        default:
        - 30
        - 60
        - 120
        - 240
        - 360
        - 480
        - 600
        - 900
        description: 'Holdable goal: candidate windows (s) of the trailing mean concentration; the line''s
          memory is the one that best explains the flow velocity (largest R^2 of a straight line).'
      goal_margin_quantile:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.1
        description: 'Holdable goal: the velocity margin above the threshold is minus this quantile of
          the fit''s residuals (at the holdable concentration this share of the seconds lies below the
          threshold).'
      goal_min_r2:
        type: number
        minimum: 0
        maximum: 1
        default: 0.1
        description: 'Holdable goal: a line memory explaining less of the velocity''s variance than this
          is no relation; the goal stays the source''s (with a warning).'
      goal_band_pct:
        type: number
        exclusiveMinimum: 0
        default: 0.5
        description: 'Holdable goal: goal rows have a trailing mean within this many points of the holdable
          concentration, the band widened by as much until min_goal_rows are found.'
      safety_weight:
        type: number
        minimum: 0
        default: 1.0
        description: Weight of the safety term (w_s of eq. 15).
      tendency:
        type: string
        enum:
        - one_sided
        - signed
        default: signed
        description: 'Tendency term r^j: ''signed'' is d_prev - d_next; ''one_sided'' is the source''s
          eq. 17, never positive, so a policy that stops dredging and lets the state settle scores its
          best return (docs/reward.md).'
      som_confirm_share:
        type: number
        minimum: 0
        default: 1.0
        description: The SOM confirms a channel whose contribution is at least this times the uniform
          share.
      rolling_s:
        type: integer
        minimum: 1
        default: 60
        description: Smoothing window (s) of the operator figure.
      episode_merge_s:
        type: integer
        minimum: 0
        default: 10
        description: Alarm runs fewer than this many seconds apart count as one episode.
  dynamics:
    type: object
    description: CNN state-transition model, improved vs conventional (source §3.2, §4.2, Table 2, Fig.
      11).
    additionalProperties: false
    default: {}
    properties:
      archs:
        type: array
        items:
          type: string
          enum:
          - improved
          - conventional
        minItems: 1
        uniqueItems: true
        default:
        - improved
        - conventional
        description: Architectures trained and compared.
      threads:
        type: integer
        minimum: 1
        default: 2
        description: Torch threads of the improved ensemble's job (the agents wait for it); the conventional
          one has 1.
      epochs:
        type: integer
        minimum: 1
        default: 15
        description: Passes over the training windows, every member.
      batch_size:
        type: integer
        minimum: 1
        default: 256
        description: Mini-batch size.
      lr:
        type: number
        exclusiveMinimum: 0
        default: 0.003
        description: Adam step size (eq. 10), improved.
      sgd_lr:
        type: number
        exclusiveMinimum: 0
        default: 0.3
        description: SGD step size, conventional (1.0 diverged on the development data).
      sgd_momentum:
        type: number
        minimum: 0
        maximum: 1
        default: 0.0
        description: 0 is plain SGD, the source's baseline.
      weight_decay:
        type: number
        minimum: 0
        default: 0.0
        description: L2 penalty of either optimiser.
      channels:
        type: array
        items:
          type: integer
          minimum: 1
        minItems: 1
        default:
        - 64
        - 64
        description: Convolution widths (Table 4).
      kernel:
        type: integer
        minimum: 1
        default: 3
        description: Square convolution kernel, same padding.
      pool:
        type: integer
        minimum: 1
        default: 2
        description: Pooling region and stride (ceil mode).
      hidden:
        type: integer
        minimum: 1
        default: 128
        description: Width of the fully connected head.
      ensemble:
        type: integer
        minimum: 1
        default: 5
        description: Members of the improved ensemble (the conventional model is one).
      rollout_starts:
        type: integer
        minimum: 1
        default: 200
        description: Held-out starting points per rollout horizon.
      horizons:
        type: array
        items:
          type: integer
          minimum: 1
        minItems: 1
        default:
        - 10
        - 60
        - 300
        description: Open-loop rollout horizons (steps = s at 1 Hz).
      limit_horizons:
        type: array
        items:
          type: integer
          minimum: 1
        default:
        - 60
        description: Rollout horizons (s) at which the violations the learned world sees are scored (besides
          one step).
      limit_starts:
        type: integer
        minimum: 1
        default: 500
        description: Held-out starting points of those rollouts (evenly spaced; 2,000 cost 28 s).
      accuracy_tolerance:
        type: number
        exclusiveMinimum: 0
        default: 0.1
        description: Accuracy counts predictions with every code element within this many training stds.
  agents:
    type: object
    description: TD3 (Alg. 1) and DDPG (eq. 20-22) against the learned dredger (source §4.4, Table 4).
    additionalProperties: false
    default: {}
    properties:
      episodes:
        type: integer
        minimum: 1
        default: 1000
        description: Training episodes per seed (Table 4).
      episode_steps:
        type: integer
        minimum: 1
        default: 500
        description: Steps per episode (Table 4); every episode starts from a seeded reset.
      decision_s:
        type: integer
        minimum: 1
        default: 1
        description: 'Seconds each action is held (the decision interval): one agent step is this many
          seconds of the learned world, its reward their mean; gamma discounts per decision (the source:
          1).'
      batch_size:
        type: integer
        minimum: 1
        default: 32
        description: Mini-batch of transitions per update (Table 4).
      real_share:
        type: number
        minimum: 0
        maximum: 0.9
        default: 0.0
        description: 'Share of every mini-batch drawn from the logged transitions (the offline dataset;
          MBPO''s and MOPO''s real data), the rest from the model''s replay buffer (0: the source''s,
          model data only).'
      actor_lr:
        type: number
        exclusiveMinimum: 0
        default: 0.001
        description: Actor learning rate alpha (Table 4).
      critic_lr:
        type: number
        exclusiveMinimum: 0
        default: 0.002
        description: Critic learning rate beta (Table 4).
      gamma:
        type: number
        minimum: 0
        maximum: 1
        default: 0.99
        description: Discount factor (Table 4).
      tau:
        type: number
        maximum: 1
        exclusiveMinimum: 0
        default: 0.001
        description: Soft target update rate (Table 4).
      hidden:
        type: array
        items:
          type: integer
          minimum: 1
        minItems: 1
        default:
        - 64
        - 64
        description: Hidden widths of actor and critics (Table 4).
      buffer_size:
        type: integer
        minimum: 1
        default: 100000
        description: Replay capacity per seed; the oldest transition goes first.
      warmup_steps:
        type: integer
        minimum: 0
        default: 1000
        description: Steps of uniformly random actions before learning starts.
      explore_noise:
        type: number
        minimum: 0
        default: 0.1
        description: Std of the Gaussian exploration noise, in units of half the action range.
      target_noise:
        type: number
        minimum: 0
        default: 0.2
        description: Std of the target policy noise (smoothing and softmax samples), half-range units.
      target_noise_clip:
        type: number
        minimum: 0
        default: 0.5
        description: Clip of the target policy noise (half-range units).
      per_alpha:
        type: number
        minimum: 0
        default: 0.6
        description: PER exponent zeta of p = (|TD| + eps)^zeta (eq. 23).
      per_beta0:
        type: number
        minimum: 0
        maximum: 1
        default: 0.4
        description: Initial IS exponent beta of PER, annealed linearly to 1 (eq. 23).
      per_eps:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-06
        description: 'PER''s eps: every transition keeps a chance.'
      softmax_samples:
        type: integer
        minimum: 1
        default: 10
        description: Target actions M sampled for the softmax target (eq. 24).
      softmax_beta:
        type: number
        minimum: 0
        default: 0.05
        description: Inverse temperature of the softmax target (eq. 24); SD3's for BipedalWalker, Hopper,
          Humanoid.
      per:
        type:
        - boolean
        - 'null'
        default: null
        description: 'Prioritised replay (eq. 23); null: the algorithm''s (td3 on, ddpg off).'
      softmax:
        type:
        - boolean
        - 'null'
        default: null
        description: 'Softmax target (eq. 24); null: the algorithm''s (td3 on, ddpg off).'
      twin:
        type:
        - boolean
        - 'null'
        default: null
        description: 'Twin critics, min target; null: the algorithm''s (td3 on, ddpg off).'
      delay:
        type:
        - integer
        - 'null'
        minimum: 1
        default: null
        description: 'Actor and target update every this many updates; null: the algorithm''s (td3 5,
          ddpg 1).'
      smoothing:
        type:
        - boolean
        - 'null'
        default: null
        description: 'Target policy smoothing; null: the algorithm''s (td3 on, ddpg off).'
      checkpoint_every:
        type: integer
        minimum: 1
        default: 50
        description: Episodes between checkpoints (results do not depend on it; each writes the replay
          buffers).
      log_every:
        type: integer
        minimum: 1
        default: 10
        description: Episodes between progress lines.
      algos:
        type: array
        items:
          type: string
          enum:
          - td3
          - ddpg
        minItems: 1
        uniqueItems: true
        default:
        - td3
        - ddpg
        description: Algorithms trained and compared.
      threads:
        type: integer
        minimum: 1
        default: 1
        description: Torch threads per job (the algorithms train side by side).
      seeds:
        type: array
        items:
          type: integer
          minimum: 0
        minItems: 1
        default:
        - 0
        - 1
        - 2
        description: 'Seeds: one independent learner each, trained together in one job.'
      transition_noise:
        type: number
        minimum: 0
        default: 1.0
        description: 'Random transition noise (source §5.3): times the model''s residual std; 0: deterministic.'
      uncertainty_penalty:
        type: number
        minimum: 0
        default: 0.0
        description: 'Beyond the source: MOPO''s lambda, reward minus lambda times the ensemble spread.'
      bounded:
        type:
        - boolean
        - 'null'
        default: true
        description: 'Keep the learned env''s state within its range in the training codes (a world of
          14-element codes drifts out of it under exploration; false: the source''s); null: only when
          the SDAE carries channels beside its code (docs/fidelity.md).'
      rate_limit_m_min_per_s:
        type:
        - number
        - 'null'
        exclusiveMinimum: 0
        default: null
        description: 'Largest setpoint change per second; null: the percentile of the operators'' changes.'
      rate_limit_percentile:
        type: number
        maximum: 100
        exclusiveMinimum: 0
        default: 99.0
        description: Percentile of the operators' setpoint changes per second, while dredging, that is
          the rate limit.
      eval_starts:
        type: integer
        minimum: 1
        default: 20
        description: Fixed training windows where the operator is replayed and each policy scored.
  offline:
    type: object
    description: 'TD3+BC and IQL (d3rlpy''s defaults) on the logged transitions only: the offline RL baselines.'
    additionalProperties: false
    default: {}
    properties:
      algos:
        type: array
        items:
          type: string
          enum:
          - td3bc
          - iql
        minItems: 1
        uniqueItems: true
        default:
        - td3bc
        - iql
        description: Offline baselines trained.
      threads:
        type: integer
        minimum: 1
        default: 1
        description: Torch threads per job.
      seeds:
        type: array
        items:
          type: integer
          minimum: 0
        minItems: 1
        default:
        - 0
        - 1
        - 2
        description: Seeds, trained one after another in one job.
      gradient_steps:
        type: integer
        minimum: 1
        default: 2000
        description: Gradient steps per seed (batch 256, d3rlpy's default); ~10 ms each for TD3+BC, ~14
          ms for IQL.
      log_interval:
        type: integer
        minimum: 1
        default: 200
        description: Gradient steps per row of curve.csv.
  pi:
    type: object
    description: PI loop on the concentration with overriding limits, SIMC-tuned (beyond the source).
    additionalProperties: false
    default: {}
    properties:
      approach_margin:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.05
        description: A limiter acts this share of its channel's training range before the safety threshold.
      override_gain:
        type: number
        exclusiveMinimum: 0
        default: 0.05
        description: A limiter's slow-down per second at its threshold, as a share of the setpoint range.
      tau_c_s:
        type:
        - number
        - 'null'
        exclusiveMinimum: 0
        default: null
        description: 'SIMC''s closed-loop time constant (s); null: the dead time (SIMC''s tight setting).'
      filter_s:
        type:
        - number
        - 'null'
        minimum: 0
        default: null
        description: 'Time constant of the concentration''s measurement filter (s); null: half the dead
          time.'
      max_delay_s:
        type: integer
        minimum: 0
        maximum: 600
        default: 60
        description: Largest dead time (s) the identification tries.
      rate_limit_percentile:
        type: number
        maximum: 100
        exclusiveMinimum: 0
        default: 99.0
        description: 'Without a policy: the percentile of the operators'' setpoint changes per second:
          the rate limit.'
  forecast:
    type: object
    description: The line model of the predictive guard (beyond the source).
    additionalProperties: false
    default: {}
    properties:
      memory_candidates_s:
        type: array
        items:
          type: integer
          minimum: 2
        default:
        - 60
        - 120
        - 240
        - 360
        - 480
        - 600
        - 900
        description: Trailing windows (s) tried for the line's memory; the one that best explains the
          velocity is kept.
      leads_s:
        type: array
        items:
          type: integer
          minimum: 1
        default:
        - 30
        - 60
        - 120
        - 180
        - 300
        description: Seconds ahead the guard looks.
      coverage:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.95
        description: Share of the calibration rows whose unsafe-side error the margin covers (split conformal).
      min_r2:
        type: number
        maximum: 1
        default: 0.5
        description: The guard checks a (channel, lead) whose calibration R² is at least this.
      calibration_share:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.25
        description: The last share of the training rows, held back to calibrate.
      yield_window_s:
        type: integer
        minimum: 2
        default: 120
        description: Trailing window (s) of the soil's yield (Cv per m/min).
      mix_s:
        type: number
        exclusiveMinimum: 0
        default: 15.0
        description: Lag (s) of the fresh concentration after a setpoint change.
      bias_window_s:
        type: integer
        minimum: 1
        default: 30
        description: Trailing window (s) of the residual carried forward.
  evaluate:
    type: object
    description: Every controller from the same held-out starts, on the learned model and the plant.
    additionalProperties: false
    default: {}
    properties:
      starts:
        type: integer
        minimum: 1
        default: 20
        description: Held-out start rows (evenly spaced over the test split).
      horizon_s:
        type: integer
        minimum: 10
        default: 500
        description: Horizon on the learned env and the short one on the plant (s).
      long_horizon_s:
        type: integer
        minimum: 10
        default: 3600
        description: The long horizon on the plant (s).
      warmup_s:
        type: integer
        minimum: 1
        default: 30
        description: Raw rows before a start that a deployed controller has seen (its history).
      step_factors:
        type: array
        items:
          type: number
          minimum: 0
        default:
        - 0.7
        - 1.3
        description: 'Validity: the setpoint is stepped to these multiples of the one in force.'
      step_holds_s:
        type: array
        items:
          type: integer
          minimum: 2
        default:
        - 60
        - 120
        - 300
        - 600
        description: 'Validity: the step is compared after these many seconds.'
      step_average_s:
        type: integer
        minimum: 1
        default: 10
        description: 'Validity: the change is the mean of the hold''s last seconds.'
      pipe_diameter_m:
        type:
        - number
        - 'null'
        exclusiveMinimum: 0
        default: null
        description: 'Discharge pipe diameter for eq. 1 in the learned env; null: the plant''s (unknown
          for own logs).'
      threads:
        type: integer
        minimum: 1
        default: 1
        description: Processes of each evaluate-rollouts job's plant rollouts (the rule's threads; one
          (policy, start) per task). 1 on 2 cores, where the jobs run beside TD3's training; more on a
          cluster.
      guarded:
        type: array
        items:
          type: string
        default:
        - pi
        - td3
        description: Controllers also evaluated inside the predictive guard (rows NAME+guard, on the plant
          only).
