# A network where the tasking scheme matters (the benchmark's coordination-v1): nine overlapping
# sites at 30-40 deg N between 60 W and 60 E over 40 objects of an arc of the geostationary belt
# (80 W to 80 E). The objects stay in view of the sites that see them for the whole episode, so
# every step each sensor measures one, and what the network knows depends on how the sensors
# share the objects out: several sensors on one object (full-state fixes, Sec. 3.2) make one
# measurement, the others are wasted. With the corrected studies' filter (1 km and 1 m/s
# initial errors, 316 m fixes) and a velocity random walk of 1 cm/s per step, an object left
# alone for an hour grows to a few km^2.
#
# Measured (docs/benchmark.md): greedy, decentralised or centralised, sends most sensors to the
# same object (88 % of its taskings duplicate another); coordinated_greedy and assignment share
# them out and end with a mean trace 2 to 4 times lower than greedy's and random's.
name: coordination_study
time_step_s: 100                    # as the dissertation's studies
horizon_steps: 144                  # 4 hours
greenwich_angle_deg: 0
sensors:
  min_elevation_deg: 20             # each site sees part of the arc
  sites:
    - {name: s0, lat_deg: 30, lon_deg: -60}
    - {name: s1, lat_deg: 35, lon_deg: -45}
    - {name: s2, lat_deg: 40, lon_deg: -30}
    - {name: s3, lat_deg: 30, lon_deg: -15}
    - {name: s4, lat_deg: 35, lon_deg: 0}
    - {name: s5, lat_deg: 40, lon_deg: 15}
    - {name: s6, lat_deg: 30, lon_deg: 30}
    - {name: s7, lat_deg: 35, lon_deg: 45}
    - {name: s8, lat_deg: 40, lon_deg: 60}
targets:
  count: 40                         # the arc's objects
  elements:
    sma_km: {uniform: [42154.0, 42174.0]}
    ecc: 0
    inc_deg: {uniform: [0, 2]}
    raan_deg: 0
    argp_deg: 0
    arg_lat_deg: {uniform: [-80, 80]}
filter:
  process_noise_diag: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-8, 1.0e-8, 1.0e-8]
  measurement_noise_diag: [0.1, 0.1, 0.1, 1.0e-6, 1.0e-6, 1.0e-6]
  initial_covariance_diag: [1, 1, 1, 1.0e-6, 1.0e-6, 1.0e-6]
  initial_covariance_scale: 1
  initial_estimate_error: sampled
  sigma_points: {alpha: 1.0e-3, beta: 2, kappa: -3}
  square_root: cholesky
custody_threshold_km2: null
forecast: open_loop
observation:
  features: [covariance_diagonals, visibility_discrete]
  scale: none
  transform: symlog
  share_other_sensors: false
masks:
  visibility: true
  wasted_action: false
  custody: false
  enforce: true
  on_invalid_action: null
reward:
  components:
    - {name: mean_trace_sigmoid, x0: 100, k: -0.02}
    - {name: active_action_subsidy, epsilon: 0.1}
    - {name: invalid_action_penalty, epsilon: 0.1}
  combine: sum
  credit: team
terminate_when_all_lost: false
