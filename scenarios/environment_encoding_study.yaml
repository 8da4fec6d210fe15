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
