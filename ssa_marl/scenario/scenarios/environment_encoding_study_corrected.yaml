# Environment encoding study (Tables 5.4, 5.5, 5.8) with parameters that keep a CORRECT filter
# meaningful. Table 5.8's P0 velocity variance (0.01-0.1 km^2/s^2, 100-316 m/s) and Q (velocity
# 1e-5 km^2/s^2 per step) make every unobserved covariance of a correct filter pass the custody
# threshold within a few steps, so custody is lost by t ~ 25 whatever the policy. Changes:
#   P0 = U(1, 10) x diag(1 km^2 x3, 1e-7 km^2/s^2 x3): 1-3 km and 0.3-1 m/s;
#   Q  = diag(1e-3 km^2 x3, 1e-9 km^2/s^2 x3);
#   R  = diag(0.1 km^2 x3, 1e-6 km^2/s^2 x3): Table 5.8's position noise, 1 m/s in velocity
#        (Table 5.8's 100 m/s velocity noise makes a velocity measurement worthless);
#   z-score coefficients regenerated for this scenario with ssa-marl calibrate-reward;
#   observation of order one: Table 5.7 scaling, then symlog (sign(x) ln(1 + |x|)).
# Unmeasured targets then leave custody after about 60-90 steps; greedy, random and null
# separate from about N = 5 (docs/reproduction.md).
name: environment_encoding_study_corrected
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
  process_noise_diag: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-9, 1.0e-9, 1.0e-9]
  measurement_noise_diag: [0.1, 0.1, 0.1, 1.0e-6, 1.0e-6, 1.0e-6]
  initial_covariance_diag: [1, 1, 1, 1.0e-7, 1.0e-7, 1.0e-7]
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
  transform: symlog
  share_other_sensors: false
masks:                              # Eq. 5.15: visibility x wasted action x custody
  visibility: true
  wasted_action: true
  custody: true
  enforce: true
  on_invalid_action: null           # null: a masked action is not executed (counted) | raise
reward:                             # Eq. 5.24; coefficients: ssa-marl calibrate-reward --episodes 3
  components:
    - {name: median_trace_sigmoid, x0: 1.0e4, k: -1.0e-4, scale: 1, mean: 0.7213, std: 0.01877}
    - {name: custody_fraction, mean: 0.8959, std: 0.1688}
    - {name: information_gain, mean: 0.659, std: 2.028}
  combine: zscore
  credit: team
terminate_when_all_lost: false      # Sec. 6.2.1 truncated training episodes when all were lost
