scenario:
  name: coordination_study
  time_step_s: 100.0
  horizon_steps: 144
  greenwich_angle_deg: 0.0
  epoch: null
  earth:
    model: dissertation
  sensors:
    min_elevation_deg: 20.0
    measurement_requires_visibility: true
    sites:
    - name: s0
      lat_deg: 30.0
      lon_deg: -60.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s1
      lat_deg: 35.0
      lon_deg: -45.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s2
      lat_deg: 40.0
      lon_deg: -30.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s3
      lat_deg: 30.0
      lon_deg: -15.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s4
      lat_deg: 35.0
      lon_deg: 0.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s5
      lat_deg: 40.0
      lon_deg: 15.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s6
      lat_deg: 30.0
      lon_deg: 30.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s7
      lat_deg: 35.0
      lon_deg: 45.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: s8
      lat_deg: 40.0
      lon_deg: 60.0
      alt_km: 0.0
      measurement:
        model: full_state
        noise_std: null
      constraints:
        kind: none
      slew_rate_deg_s: null
      settle_s: 0.0
  targets:
    count: 40
    elements:
      sma_km:
        uniform:
        - 42154.0
        - 42174.0
      ecc: 0.0
      inc_deg:
        uniform:
        - 0.0
        - 2.0
      raan_deg: 0.0
      argp_deg: 0.0
      arg_lat_deg:
        uniform:
        - -80.0
        - 80.0
    tle_file: null
    regimes: null
    unpropagatable: skip
    max_epoch_age_days: 30.0
  filter:
    process_noise_diag:
    - 0.001
    - 0.001
    - 0.001
    - 1.0e-08
    - 1.0e-08
    - 1.0e-08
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
    dynamics: two_body
  truth:
    propagator: two_body
    process_noise: false
  custody_threshold_km2: null
  custody_sticky: null
  forecast: open_loop
  observation:
    features:
    - covariance_diagonals
    - visibility_discrete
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
      mean: null
      std: null
      x0: 0.5
      k: -4.0
      scale: 1.0
    combine: sum
    credit: team
  terminate_when_all_lost: false
scheme: centralised
algo: maskable_ppo
net: autoregressive
critic: local
hyper:
  learning_rate: 0.0003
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
num_envs: 1
timesteps: 100000
scenario_source: coordination_study
overrides:
  reward.components:
  - name: mean_trace_sigmoid
    x0: 0.5
    k: -4
command:
- ssa-marl
- train
- coordination_study
- --scheme
- centralised
- --net
- autoregressive
- --timesteps
- '100000'
- --set
- 'reward.components=[{name: mean_trace_sigmoid, x0: 0.5, k: -4}]'
- --out
- runs/coord_ar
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
env_steps: 100352
