scenario:
  name: public_catalogue_study
  time_step_s: 100.0
  horizon_steps: 96
  greenwich_angle_deg: 0.0
  epoch: '2022-08-08T12:00:00Z'
  earth:
    model: wgs84
  sensors:
    min_elevation_deg: 3.0
    measurement_requires_visibility: true
    sites:
    - name: eglin_fps85
      lat_deg: 30.57
      lon_deg: -86.21
      alt_km: 0.03
      measurement:
        model: range_az_el
        noise_std:
        - 0.02
        - 0.0003
        - 0.0003
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 13000.0
        azimuth_deg: null
        elevation_deg: null
        face:
          azimuth_deg: 180.0
          elevation_deg: 45.0
          half_angle_deg: 60.0
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: cape_cod_pave_paws
      lat_deg: 41.75
      lon_deg: -70.54
      alt_km: 0.08
      measurement:
        model: range_az_el
        noise_std:
        - 0.03
        - 0.0005
        - 0.0005
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 5556.0
        azimuth_deg:
        - 347.0
        - 227.0
        elevation_deg:
        - 3.0
        - 85.0
        face: null
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: beale_pave_paws
      lat_deg: 39.14
      lon_deg: -121.35
      alt_km: 0.11
      measurement:
        model: range_az_el
        noise_std:
        - 0.03
        - 0.0005
        - 0.0005
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 5556.0
        azimuth_deg:
        - 66.0
        - 306.0
        elevation_deg:
        - 3.0
        - 85.0
        face: null
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: clear_uewr
      lat_deg: 64.29
      lon_deg: -149.19
      alt_km: 0.17
      measurement:
        model: range_az_el
        noise_std:
        - 0.03
        - 0.0005
        - 0.0005
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 5556.0
        azimuth_deg:
        - 124.0
        - 4.0
        elevation_deg:
        - 3.0
        - 85.0
        face: null
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: thule_uewr
      lat_deg: 76.57
      lon_deg: -68.3
      alt_km: 0.23
      measurement:
        model: range_az_el
        noise_std:
        - 0.03
        - 0.0005
        - 0.0005
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 5556.0
        azimuth_deg:
        - 305.0
        - 185.0
        elevation_deg:
        - 3.0
        - 85.0
        face: null
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: fylingdales_sspar
      lat_deg: 54.36
      lon_deg: -0.67
      alt_km: 0.26
      measurement:
        model: range_az_el
        noise_std:
        - 0.03
        - 0.0005
        - 0.0005
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 4800.0
        azimuth_deg: null
        elevation_deg:
        - 3.0
        - 85.0
        face: null
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: cavalier_parcs
      lat_deg: 48.72
      lon_deg: -97.9
      alt_km: 0.49
      measurement:
        model: range_az_el
        noise_std:
        - 0.03
        - 0.0005
        - 0.0005
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 3300.0
        azimuth_deg: null
        elevation_deg: null
        face:
          azimuth_deg: 8.0
          elevation_deg: 25.0
          half_angle_deg: 60.0
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: cobra_dane
      lat_deg: 52.74
      lon_deg: 174.09
      alt_km: 0.07
      measurement:
        model: range_az_el
        noise_std:
        - 0.02
        - 0.0003
        - 0.0003
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 4600.0
        azimuth_deg: null
        elevation_deg: null
        face:
          azimuth_deg: 319.0
          elevation_deg: 20.0
          half_angle_deg: 60.0
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: space_fence
      lat_deg: 8.72
      lon_deg: 167.73
      alt_km: 0.01
      measurement:
        model: range_az_el
        noise_std:
        - 0.01
        - 0.0002
        - 0.0002
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 3000.0
        azimuth_deg: null
        elevation_deg: null
        face:
          azimuth_deg: 0.0
          elevation_deg: 90.0
          half_angle_deg: 45.0
      slew_rate_deg_s: null
      settle_s: 0.0
    - name: altair
      lat_deg: 9.4
      lon_deg: 167.48
      alt_km: 0.01
      measurement:
        model: range_az_el
        noise_std:
        - 0.02
        - 0.0002
        - 0.0002
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 40000.0
        azimuth_deg: null
        elevation_deg: null
        face: null
      slew_rate_deg_s: 1.0
      settle_s: 10.0
    - name: millstone
      lat_deg: 42.62
      lon_deg: -71.49
      alt_km: 0.12
      measurement:
        model: range_az_el
        noise_std:
        - 0.02
        - 0.0002
        - 0.0002
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 40000.0
        azimuth_deg: null
        elevation_deg: null
        face: null
      slew_rate_deg_s: 1.0
      settle_s: 10.0
    - name: holt_c_band
      lat_deg: -21.82
      lon_deg: 114.17
      alt_km: 0.01
      measurement:
        model: range_az_el
        noise_std:
        - 0.02
        - 0.0003
        - 0.0003
        range_rate: false
      constraints:
        kind: radar
        min_range_km: 0.0
        max_range_km: 6000.0
        azimuth_deg: null
        elevation_deg: null
        face: null
      slew_rate_deg_s: 1.0
      settle_s: 10.0
    - name: geodss_socorro
      lat_deg: 33.82
      lon_deg: -106.66
      alt_km: 1.51
      measurement:
        model: ra_dec
        noise_std:
        - 1.0e-05
        - 1.0e-05
      constraints:
        kind: optical
        max_sun_elevation_deg: -12.0
        solar_exclusion_deg: 30.0
        shadow: conical
        min_illumination: 0.5
      slew_rate_deg_s: 2.0
      settle_s: 15.0
    - name: geodss_maui
      lat_deg: 20.71
      lon_deg: -156.26
      alt_km: 3.06
      measurement:
        model: ra_dec
        noise_std:
        - 1.0e-05
        - 1.0e-05
      constraints:
        kind: optical
        max_sun_elevation_deg: -12.0
        solar_exclusion_deg: 30.0
        shadow: conical
        min_illumination: 0.5
      slew_rate_deg_s: 2.0
      settle_s: 15.0
    - name: geodss_diego_garcia
      lat_deg: -7.41
      lon_deg: 72.45
      alt_km: 0.0
      measurement:
        model: ra_dec
        noise_std:
        - 1.0e-05
        - 1.0e-05
      constraints:
        kind: optical
        max_sun_elevation_deg: -12.0
        solar_exclusion_deg: 30.0
        shadow: conical
        min_illumination: 0.5
      slew_rate_deg_s: 2.0
      settle_s: 15.0
    - name: sst_exmouth
      lat_deg: -21.82
      lon_deg: 114.17
      alt_km: 0.05
      measurement:
        model: ra_dec
        noise_std:
        - 5.0e-06
        - 5.0e-06
      constraints:
        kind: optical
        max_sun_elevation_deg: -12.0
        solar_exclusion_deg: 30.0
        shadow: conical
        min_illumination: 0.5
      slew_rate_deg_s: 2.0
      settle_s: 15.0
    - name: mosss_moron
      lat_deg: 37.17
      lon_deg: -5.61
      alt_km: 0.09
      measurement:
        model: ra_dec
        noise_std:
        - 1.0e-05
        - 1.0e-05
      constraints:
        kind: optical
        max_sun_elevation_deg: -12.0
        solar_exclusion_deg: 30.0
        shadow: conical
        min_illumination: 0.5
      slew_rate_deg_s: 2.0
      settle_s: 15.0
  targets:
    count: 100
    elements: null
    tle_file: data/celestrak_active_20220808.tle.gz
    regimes: null
    unpropagatable: skip
    max_epoch_age_days: 30.0
  filter:
    process_noise_diag:
    - 0.0025
    - 0.0025
    - 0.0025
    - 1.0e-07
    - 1.0e-07
    - 1.0e-07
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
    dynamics: j2
  truth:
    propagator: sgp4
    process_noise: false
  custody_threshold_km2: null
  custody_sticky: null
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
      mean: null
      std: null
      x0: 100.0
      k: -0.02
      scale: 1.0
    - name: active_action_subsidy
      mean: null
      std: null
      epsilon: 0.1
    - name: invalid_action_penalty
      mean: null
      std: null
      epsilon: 0.1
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
num_envs: 2
pretrain:
  teacher: forecast_greedy
  steps: 9600
  epochs: 10
timesteps: 200000
scenario_source: public_catalogue_study
overrides:
  targets.count: 100
  horizon_steps: 96
  observation.features:
  - covariance_diagonals
  - visibility_discrete
  - pass_steps_remaining
  - gap_after_pass
command:
- ssa-marl
- train
- public_catalogue_study
- --set
- targets.count=100
- --set
- horizon_steps=96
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
- '9600'
- --pretrain-epochs
- '10'
- --out
- runs/learning/catalogue100_bc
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
status: interrupted
env_steps: 45506
pretrain_result:
  samples: 163200
  agreement: 0.8647671341896057
  nontrivial_agreement: 0.8049543499946594
  value_rmse: 26.85663414001465
