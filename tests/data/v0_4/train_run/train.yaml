scenario:
  name: environment_encoding_study_corrected
  time_step_s: 100.0
  horizon_steps: 6
  greenwich_angle_deg: 0.0
  epoch: null
  earth:
    model: dissertation
  sensors:
    min_elevation_deg: 0.0
    measurement_requires_visibility: true
    sites:
    - name: s0
      lat_deg: 0.0
      lon_deg: 0.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
  targets:
    count: 4
    elements:
      sma_km: 6778.1363
      ecc: 0.0
      inc_deg: 0.0
      raan_deg: 0.0
      argp_deg: 0.0
      arg_lat_deg: 0.0
    tle_file: null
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
    - 1.0e-07
    - 1.0e-07
    - 1.0e-07
    initial_covariance_scale:
      uniform:
      - 1.0
      - 10.0
    initial_estimate_error: sampled
    sigma_points:
      alpha: 0.001
      beta: 2.0
      kappa: -3.0
    square_root: cholesky
    dynamics: two_body
  truth:
    propagator: two_body
    process_noise: false
  custody_threshold_km2: 4000.0
  custody_sticky: null
  forecast: open_loop
  observation:
    features:
    - action_mask
    - visibility
    - visibility_rate
    - windows_remaining
    - time_to_next_window
    - custody_proximity
    - custody_proximity_rate
    - staleness
    - covariance_trace
    - covariance_trace_rate
    scale: dissertation
    share_other_sensors: false
    transform: symlog
    clip: 1.0e+30
  masks:
    visibility: true
    wasted_action: true
    custody: true
    enforce: true
    on_invalid_action: 'null'
  reward:
    components:
    - name: median_trace_sigmoid
      mean: 0.7213
      std: 0.01877
      x0: 10000.0
      k: -0.0001
      scale: 1.0
    - name: custody_fraction
      mean: 0.8959
      std: 0.1688
    - name: information_gain
      mean: 0.659
      std: 2.028
    combine: zscore
    credit: team
  terminate_when_all_lost: false
scheme: decentralised
algo: maskable_ppo
net: mlp
critic: local
hyper:
  learning_rate: 0.0003
  rollout_steps: 32
  batch_size: 16
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_advantage: true
  net_arch:
  - 8
  activation: tanh
preset: null
agent_id: false
seed: 0
n_envs: 2
timesteps: 64
scenario_source: environment_encoding_study_corrected
overrides:
  targets.count: 4
  horizon_steps: 6
command:
- ssa-marl
- train
- environment_encoding_study_corrected
- --set
- targets.count=4
- --set
- horizon_steps=6
- --scheme
- decentralised
- --timesteps
- '64'
- --n-envs
- '2'
- --hyper
- net_arch=[8]
- --hyper
- rollout_steps=32
- --hyper
- batch_size=16
- --quiet
- --checkpoint-every
- '32'
- --out
- /tmp/v04out/train_run
versions:
  python: 3.11.7
  ssa-marl: 0.5.0
  numpy: 2.4.6
  scipy: 1.17.1
  torch: 2.13.0+cpu
  stable-baselines3: 2.9.2
  sb3-contrib: 2.9.2
  gymnasium: 1.2.2
  pettingzoo: 1.28.0
status: finished
env_steps: 64
