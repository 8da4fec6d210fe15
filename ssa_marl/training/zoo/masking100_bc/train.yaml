scenario:
  name: action_masking_study_corrected
  time_step_s: 100.0
  horizon_steps: 288
  greenwich_angle_deg: 0.0
  sensors:
    min_elevation_deg: 0.0
    measurement_requires_visibility: true
    sites:
    - name: s0
      lat_deg: 0.0
      lon_deg: 0.0
      alt_km: 0.0
    - name: s1
      lat_deg: 0.0
      lon_deg: 45.0
      alt_km: 0.0
    - name: s2
      lat_deg: 45.0
      lon_deg: 0.0
      alt_km: 0.0
  targets:
    count: 100
    elements:
      sma_km:
        uniform:
        - 6778.1363
        - 7178.1363
      ecc: 0.0
      inc_deg:
        uniform:
        - 0.0
        - 90.0
      raan_deg:
        uniform:
        - 0.0
        - 360.0
      argp_deg: 0.0
      arg_lat_deg:
        uniform:
        - 0.0
        - 360.0
  filter:
    process_noise_diag:
    - 0.001
    - 0.001
    - 0.001
    - 1.0e-09
    - 1.0e-09
    - 1.0e-09
    measurement_noise_diag:
    - 0.1
    - 0.1
    - 0.1
    - 1.0e-06
    - 1.0e-06
    - 1.0e-06
    initial_covariance_diag:
    - 1.0
    - 1.0
    - 1.0
    - 1.0e-06
    - 1.0e-06
    - 1.0e-06
    initial_covariance_scale: 1.0
    initial_estimate_error: sampled
    sigma_points:
      alpha: 0.001
      beta: 2.0
      kappa: -3.0
    square_root: cholesky
  custody_threshold_km2: null
  forecast: open_loop
  observation:
    features:
    - covariance_diagonals
    - visibility_discrete
    - pass_steps_remaining
    - gap_after_pass
    scale: none
    share_other_sensors: false
    transform: symlog
    clip: 1.0e+30
  masks:
    visibility: true
    wasted_action: false
    custody: false
    enforce: true
    on_invalid_action: 'null'
  reward:
    components:
    - name: mean_trace_sigmoid
      x0: 100.0
      k: -0.02
      scale: null
      epsilon: null
      mean: null
      std: null
    - name: active_action_subsidy
      x0: null
      k: null
      scale: null
      epsilon: 0.1
      mean: null
      std: null
    - name: invalid_action_penalty
      x0: null
      k: null
      scale: null
      epsilon: 0.1
      mean: null
      std: null
    combine: sum
    credit: team
  terminate_when_all_lost: false
scheme: decentralised
algo: maskable_ppo
net: target_scoring
critic: local
hyper:
  learning_rate: 0.0001
  rollout_steps: 1024
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_advantage: true
  net_arch:
  - 64
  - 64
  activation: tanh
preset: null
agent_id: false
seed: 0
n_envs: 2
pretrain:
  teacher: forecast_greedy
  steps: 40000
  epochs: 10
timesteps: 200000
scenario_source: action_masking_study_corrected
overrides:
  observation.features:
  - covariance_diagonals
  - visibility_discrete
  - pass_steps_remaining
  - gap_after_pass
command:
- ssa-marl
- train
- action_masking_study_corrected
- --scheme
- decentralised
- --net
- target_scoring
- --set
- observation.features=[covariance_diagonals,visibility_discrete,pass_steps_remaining,gap_after_pass]
- --hyper
- net_arch=[64,64]
- --hyper
- learning_rate=1e-4
- --timesteps
- '200000'
- --n-envs
- '2'
- --pretrain
- forecast_greedy
- --pretrain-steps
- '40000'
- --pretrain-epochs
- '10'
- --out
- runs/learning/masking100_bc_dec
versions:
  python: 3.11.7
  ssa-marl: 0.2.0
  numpy: 2.4.6
  scipy: 1.17.1
  torch: 2.13.0+cpu
  stable-baselines3: 2.9.2
  sb3-contrib: 2.9.2
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
status: finished
env_steps: 200704
pretrain_result:
  samples: 120096
  agreement: 0.947292149066925
  nontrivial_agreement: 0.9465718865394592
  value_rmse: 9.181952476501465
