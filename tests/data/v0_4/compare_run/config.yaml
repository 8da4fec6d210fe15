command:
- ssa-marl
- compare
- environment_encoding_study_corrected
- --set
- targets.count=4
- --set
- horizon_steps=6
- --policies
- greedy,random
- --scheme
- both
- --episodes
- '2'
- --workers
- '1'
- --quiet
- --out
- /tmp/v04out/compare_run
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
policies:
- greedy
- random
scheme: both
schemes:
- decentralised
- centralised
episodes: 2
seed: 0
