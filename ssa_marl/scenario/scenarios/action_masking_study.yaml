# Action masking study: dissertation Chapter 3, Table 3.1 (environment parameters).
# Three Earth-fixed sensors, 100 uniformly distributed circular LEO RSOs, ~8 h episodes.
# Format and defaults: docs/scenarios.md.
name: action_masking_study
time_step_s: 100                    # Table 3.1: time step 100 s
horizon_steps: 288                  # Table 3.1: horizon T = 288 steps
greenwich_angle_deg: 0              # Earth rotation angle at t = 0 (not given; 0)
sensors:
  min_elevation_deg: 0              # Sec. 3.2: elevation limit is the horizon
  sites:                            # Table 3.1: sensor locations (deg N, deg E)
    - {name: s0, lat_deg: 0,  lon_deg: 0,  alt_km: 0}
    - {name: s1, lat_deg: 0,  lon_deg: 45, alt_km: 0}
    - {name: s2, lat_deg: 45, lon_deg: 0,  alt_km: 0}
targets:
  count: 100                        # Table 3.1: N = 100 RSOs
  elements:                         # Table 3.1: RSO distribution (R_E = 6378.1363 km)
    sma_km: {uniform: [6778.1363, 7178.1363]}   # U(R_E + 400, R_E + 800) km
    ecc: 0
    inc_deg: {uniform: [0, 90]}                 # U(0, pi/2) rad
    raan_deg: {uniform: [0, 360]}               # U(0, 2 pi) rad
    argp_deg: 0
    arg_lat_deg: {uniform: [0, 360]}            # AL: U(0, 2 pi) rad (true anomaly + argp)
filter:                             # Table 3.1: UKF parameters
  # Q = 1e-3 I6 [1, 1, 1, 1e-2, 1e-2, 1e-2]  (km^2, km^2/s^2 per step)
  process_noise_diag: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-5, 1.0e-5, 1.0e-5]
  # R = 0 (6 x 6)
  measurement_noise_diag: [0, 0, 0, 0, 0, 0]
  # P0 = 10 I6 [1, 1, 1, 1e-2, 1e-2, 1e-2]
  initial_covariance_diag: [10, 10, 10, 0.1, 0.1, 0.1]
  initial_covariance_scale: 1
  initial_estimate_error: sampled   # sampled from N(0, P0) | none
  sigma_points: {alpha: 1.0e-3, beta: 2, kappa: -3}
  square_root: cholesky             # cholesky (correct) | dissertation
custody_threshold_km2: null         # Chapter 3 does not track custody
forecast: open_loop                 # open_loop | closed_loop
observation:                        # Table 3.2: diag(P) (6N) and the discrete visibility map (NM)
  features: [covariance_diagonals, visibility_discrete]
  scale: {covariance_diagonals: 1.0e-4}   # Sec. 3.5 preprocessor
  share_other_sensors: false
masks:                              # Eq. 3.8: null always allowed, targets by estimated visibility
  visibility: true
  wasted_action: false
  custody: false
  enforce: true                     # the masking scheme; false = the penalty scheme (Eq. 3.9)
  on_invalid_action: null           # null: a masked action is not executed (counted) | raise
reward:                             # Eq. 3.3, Table 3.3
  components:
    - {name: mean_trace_sigmoid, x0: 5.0e3, k: -1.0e-5}   # r_base, Eq. 3.4-3.6
    - {name: active_action_subsidy, epsilon: 0.1}        # r_subsidy, Eq. 3.7
    - {name: invalid_action_penalty, epsilon: 0.1}       # r_penalty, Eq. 3.9 (0 under masking)
  combine: sum
  credit: team
terminate_when_all_lost: false
