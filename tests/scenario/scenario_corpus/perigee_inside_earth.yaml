# Malformed scenario (tests/test_scenario.py): eccentric orbit with perigee inside the Earth.
name: corpus_base
time_step_s: 100
horizon_steps: 10
greenwich_angle_deg: 0
sensors:
  min_elevation_deg: 0
  sites:
    - {name: s0, lat_deg: 0, lon_deg: 0, alt_km: 0}
    - {name: s1, lat_deg: 0, lon_deg: 45, alt_km: 0}
    - {name: s2, lat_deg: 45, lon_deg: 0, alt_km: 0}
targets:
  count: 4
  elements:
    sma_km: {uniform: [6778.1363, 7178.1363]}
    ecc: 0.1
    inc_deg: {uniform: [0, 90]}
    raan_deg: {uniform: [0, 360]}
    argp_deg: 0
    arg_lat_deg: [0, 90, 180, 270]
filter:
  process_noise_diag: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-5, 1.0e-5, 1.0e-5]
  measurement_noise_diag: [0, 0, 0, 0, 0, 0]
  initial_covariance_diag: [10, 10, 10, 0.1, 0.1, 0.1]
  initial_covariance_scale: 1
  initial_estimate_error: sampled
  sigma_points: {alpha: 1.0e-3, beta: 2, kappa: -3}
  square_root: cholesky
custody_threshold_km2: null
forecast: open_loop
