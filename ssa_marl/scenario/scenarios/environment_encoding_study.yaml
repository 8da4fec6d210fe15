# Environment encoding study: dissertation Chapter 5, training/validation configuration.
# Table 5.4 (environment), Table 5.5 "Training and Validation" column (RSO initial conditions),
# Table 5.8 (UKF). One sensor and co-located targets; the targets differ only in their initial
# covariance. Format and defaults: docs/scenarios.md.
name: environment_encoding_study
time_step_s: 100                    # Table 5.4: time step 100 s
horizon_steps: 200                  # Table 5.4: horizon T = 200 (validation; training {100, 200})
greenwich_angle_deg: 0              # Earth rotation angle at t = 0 (not given; 0)
sensors:
  min_elevation_deg: 0              # horizon
  sites:                            # Table 5.4: M = 1 sensor at (0 N, 0 E)
    - {name: s0, lat_deg: 0, lon_deg: 0, alt_km: 0}
targets:
  count: 10                         # Table 5.4: N in {2..10, 15..40}; 10 here
  elements:                         # Table 5.5, training and validation column
    sma_km: 6778.1363               # R_E + 400 km
    ecc: 0
    inc_deg: 0
    raan_deg: 0
    argp_deg: 0
    arg_lat_deg: 0                  # AL = 0 rad
filter:                             # Table 5.8
  # Q = 1e-3 I6 [1, 1, 1, 0.01, 0.01, 0.01]  (km^2, km^2/s^2 per step)
  process_noise_diag: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-5, 1.0e-5, 1.0e-5]
  # R = 0.1 I6 [1, 1, 1, 0.1, 0.1, 0.1]
  measurement_noise_diag: [0.1, 0.1, 0.1, 0.01, 0.01, 0.01]
  # P0 = U(1, 10) I6 [1, 1, 1, 0.01, 0.01, 0.01]: the diagonal, times a scale drawn per target
  initial_covariance_diag: [1, 1, 1, 0.01, 0.01, 0.01]
  initial_covariance_scale: {uniform: [1, 10]}
  initial_estimate_error: sampled   # sampled from N(0, P0) | none
  sigma_points: {alpha: 1.0e-3, beta: 2, kappa: -3}
  square_root: cholesky             # cholesky (correct) | dissertation
custody_threshold_km2: 4000         # Table 5.4: custody threshold rho (Eq. 5.1)
forecast: open_loop                 # open_loop | closed_loop
observation:                        # Table 5.1 features, Table 5.7 scaling
  features: [action_mask, visibility, visibility_rate, windows_remaining, time_to_next_window,
             custody_proximity, custody_proximity_rate, staleness, covariance_trace,
             covariance_trace_rate]
  scale: dissertation
  share_other_sensors: false
masks:                              # Eq. 5.15: visibility x wasted action x custody
  visibility: true
  wasted_action: true
  custody: true
  enforce: true
  on_invalid_action: null           # null: a masked action is not executed (counted) | raise
reward:                             # Eq. 5.24: z-scored sum, coefficients of Table 5.6
  components:
    - {name: median_trace_sigmoid, x0: 1.0e4, k: -1.0e-4, scale: 1, mean: -0.59, std: 1.11}  # Eq. 5.21, Table 5.3
    - {name: custody_fraction, mean: 0.31, std: 0.15}      # Eq. 5.22
    - {name: information_gain, mean: 4.45, std: 5.13}      # Eq. 5.23
  combine: zscore
  credit: team
terminate_when_all_lost: false      # Sec. 6.2.1 truncated training episodes when all were lost
