# A small custom scenario for the conformance tests: N = 7 targets, M = 2 sensors (N != M),
# every observation feature, all mask layers, local credit.
name: small_custom
time_step_s: 60
horizon_steps: 40
sensors:
  min_elevation_deg: 5
  sites:
    - {name: north, lat_deg: 30, lon_deg: 10, alt_km: 0.5}
    - {name: south, lat_deg: -20, lon_deg: 60}
targets:
  count: 7
  elements:
    sma_km: {uniform: [6900, 7400]}
    ecc: {uniform: [0, 0.02]}
    inc_deg: {uniform: [20, 80]}
    raan_deg: {uniform: [0, 360]}
    argp_deg: 0
    arg_lat_deg: {uniform: [0, 360]}
filter:
  process_noise_diag: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-5, 1.0e-5, 1.0e-5]
  measurement_noise_diag: [0.1, 0.1, 0.1, 0.01, 0.01, 0.01]
  initial_covariance_diag: [1, 1, 1, 0.001, 0.001, 0.001]
  initial_covariance_scale: {uniform: [1, 5]}
custody_threshold_km2: 500
forecast: closed_loop
observation:
  features: [covariance_diagonals, visibility_discrete, action_mask, visibility, visibility_rate,
             windows_remaining, time_to_next_window, custody_proximity, custody_proximity_rate,
             staleness, covariance_trace, covariance_trace_rate, custody]
  scale: dissertation
  share_other_sensors: true
  transform: symlog
masks: {visibility: true, wasted_action: true, custody: true, enforce: true}
reward:
  components:
    - median_trace_sigmoid
    - {name: active_action_subsidy, epsilon: 0.05}
    - custody_fraction
    - information_gain
  combine: sum
  credit: local
