# A mixed radar/optical sensor network on the corrected action masking study: the same
# catalogue, filter, observation and reward as action_masking_study_corrected, but the three
# sites measure what real sensors measure (docs/scenarios.md, sensors.sites[i].measurement):
# two radars (range, azimuth, elevation; s0 also range rate) and an optical telescope (right
# ascension and declination only, which can never re-initialise a track). Truth and filter stay
# two-body on the spherical Earth, so only the measurement models differ from the corrected study.
name: mixed_sensor_network
time_step_s: 100                    # Table 3.1: time step 100 s
horizon_steps: 288                  # Table 3.1: horizon T = 288 steps
greenwich_angle_deg: 0              # Earth rotation angle at t = 0 (not given; 0)
sensors:
  min_elevation_deg: 0              # Sec. 3.2: elevation limit is the horizon
  sites:                            # Table 3.1: sensor locations (deg N, deg E)
    - name: s0                      # radar: range 50 m, angles 0.3 mrad, range rate 1 cm/s
      lat_deg: 0
      lon_deg: 0
      measurement: {model: range_az_el, noise_std: [0.05, 3.0e-4, 3.0e-4, 1.0e-5], range_rate: true}
    - name: s1                      # optical telescope: 4 arcsec (2e-5 rad) in RA and Dec
      lat_deg: 0
      lon_deg: 45
      measurement: {model: ra_dec, noise_std: [2.0e-5, 2.0e-5]}
    - name: s2                      # radar without Doppler
      lat_deg: 45
      lon_deg: 0
      measurement: {model: range_az_el, noise_std: [0.05, 3.0e-4, 3.0e-4]}
targets:
  count: 100                        # Table 3.1: N = 100 RSOs
  elements:                         # Table 3.1: RSO distribution (R_E = 6378.1363 km)
    sma_km: {uniform: [6778.1363, 7178.1363]}   # U(R_E + 400, R_E + 800) km
    ecc: 0
    inc_deg: {uniform: [0, 90]}                 # U(0, pi/2) rad
    raan_deg: {uniform: [0, 360]}               # U(0, 2 pi) rad
    argp_deg: 0
    arg_lat_deg: {uniform: [0, 360]}            # AL: U(0, 2 pi) rad (true anomaly + argp)
filter:                             # UKF parameters (Table 3.1's changed as in the header)
  # Q: 1e-3 km^2 per step in position, 1e-9 km^2/s^2 in velocity (Table 3.1: 1e-3, 1e-5)
  process_noise_diag: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-9, 1.0e-9, 1.0e-9]
  # R: 316 m and 1 m/s full-state fixes (Table 3.1: R = 0)
  measurement_noise_diag: [0.1, 0.1, 0.1, 1.0e-6, 1.0e-6, 1.0e-6]
  # P0: 1 km and 1 m/s (Table 3.1: 10 km^2 and 0.1 km^2/s^2)
  initial_covariance_diag: [1, 1, 1, 1.0e-6, 1.0e-6, 1.0e-6]
  initial_covariance_scale: 1
  initial_estimate_error: sampled   # sampled from N(0, P0) | none
  sigma_points: {alpha: 1.0e-3, beta: 2, kappa: -3}
  square_root: cholesky             # cholesky (correct) | dissertation
custody_threshold_km2: null         # Chapter 3 does not track custody
forecast: open_loop                 # open_loop | closed_loop
observation:                        # Table 3.2: diag(P) (6N) and the discrete visibility map (NM)
  features: [covariance_diagonals, visibility_discrete]
  scale: none                       # (Sec. 3.5 scales diag(P) by 1e-4; see the header)
  transform: symlog
  share_other_sensors: false
masks:                              # Eq. 3.8: null always allowed, targets by estimated visibility
  visibility: true
  wasted_action: false
  custody: false
  enforce: true                     # the masking scheme; false = the penalty scheme (Eq. 3.9)
  on_invalid_action: null           # null: a masked action is not executed (counted) | raise
reward:                             # Eq. 3.3, Table 3.3
  components:
    - {name: mean_trace_sigmoid, x0: 100, k: -0.02}     # r_base, Eq. 3.4-3.6 (see the header)
    - {name: active_action_subsidy, epsilon: 0.1}        # r_subsidy, Eq. 3.7
    - {name: invalid_action_penalty, epsilon: 0.1}       # r_penalty, Eq. 3.9 (0 under masking)
  combine: sum
  credit: team
terminate_when_all_lost: false
