# The real public catalogue on a network modelled on the public space surveillance network:
# data/celestrak_active_20220808.tle.gz (6,173 element sets of CelesTrak's "active satellites",
# epochs around 2022-08-08; data/README.md gives the provenance), truth from SGP4 at an epoch
# within a day of the element sets, a J2 filter (the wrong model, as in reality), WGS84, and 17
# sites: 12 radars with their range and field of regard, 5 telescopes that need the night, a
# sunlit target and the Sun away from the line of sight.
#
# targets.count draws a seeded subset that keeps the catalogue's mix of orbit regimes (88 % LEO,
# 9 % GEO, 2.5 % MEO, 0.6 % HEO); --set targets.count=6172 takes every element set SGP4 can
# propagate (AEROCUBE 7B, decayed, is left out and named). targets.regimes: [geo] keeps one
# regime.
#
# Sites: the coordinates are those of each site's public Wikipedia article, rounded to 0.01 deg
# (altitudes to 10 m). Fields of regard follow the public descriptions: PAVE PAWS and the
# upgraded early-warning radars have two (Fylingdales three) faces of 120 deg each, 3 to 85 deg
# of elevation, and reach 5,556 km (3,000 nautical miles, the Air Force's published figure);
# the FPS-85 is a single face looking south, 45 deg up. The other ranges (FPS-85, PARCS, Cobra
# Dane, the Space Fence, the C-band radar, the deep-space dishes) are representative values, not
# published specifications; the optical sites take the defaults (nautical night, 30 deg from
# the Sun, half of the Sun's disc seen).
#
# Slew: the three dishes turn at 1 deg/s and settle in 10 s, the telescopes at 2 deg/s and
# settle in 15 s (representative values); the phased arrays steer electronically and do not
# slew. In a step of 100 s only a turn of more than 90 deg (85 deg for a telescope) costs the
# sensor the step (counted as slewing).
name: public_catalogue_study
epoch: 2022-08-08T12:00:00Z
time_step_s: 100
horizon_steps: 288                  # 8 hours
earth: {model: wgs84}
sensors:
  min_elevation_deg: 3
  sites:
    - name: eglin_fps85             # Eglin AFB, Florida: AN/FPS-85, one face south, 45 deg up
      lat_deg: 30.57
      lon_deg: -86.21
      alt_km: 0.03
      measurement: {model: range_az_el, noise_std: [0.02, 3.0e-4, 3.0e-4]}
      constraints: {kind: radar, max_range_km: 13000,
                    face: {azimuth_deg: 180, elevation_deg: 45, half_angle_deg: 60}}
    - name: cape_cod_pave_paws      # Cape Cod SFS, Massachusetts: faces 47 and 167 deg
      lat_deg: 41.75
      lon_deg: -70.54
      alt_km: 0.08
      measurement: {model: range_az_el, noise_std: [0.03, 5.0e-4, 5.0e-4]}
      constraints: {kind: radar, max_range_km: 5556, azimuth_deg: [347, 227],
                    elevation_deg: [3, 85]}
    - name: beale_pave_paws         # Beale AFB, California: faces 126 and 246 deg
      lat_deg: 39.14
      lon_deg: -121.35
      alt_km: 0.11
      measurement: {model: range_az_el, noise_std: [0.03, 5.0e-4, 5.0e-4]}
      constraints: {kind: radar, max_range_km: 5556, azimuth_deg: [66, 306],
                    elevation_deg: [3, 85]}
    - name: clear_uewr              # Clear SFS, Alaska: faces 184 and 304 deg
      lat_deg: 64.29
      lon_deg: -149.19
      alt_km: 0.17
      measurement: {model: range_az_el, noise_std: [0.03, 5.0e-4, 5.0e-4]}
      constraints: {kind: radar, max_range_km: 5556, azimuth_deg: [124, 4],
                    elevation_deg: [3, 85]}
    - name: thule_uewr              # Pituffik SB, Greenland: faces 5 and 125 deg
      lat_deg: 76.57
      lon_deg: -68.30
      alt_km: 0.23
      measurement: {model: range_az_el, noise_std: [0.03, 5.0e-4, 5.0e-4]}
      constraints: {kind: radar, max_range_km: 5556, azimuth_deg: [305, 185],
                    elevation_deg: [3, 85]}
    - name: fylingdales_sspar       # RAF Fylingdales, England: three faces, all around
      lat_deg: 54.36
      lon_deg: -0.67
      alt_km: 0.26
      measurement: {model: range_az_el, noise_std: [0.03, 5.0e-4, 5.0e-4]}
      constraints: {kind: radar, max_range_km: 4800, elevation_deg: [3, 85]}
    - name: cavalier_parcs          # Cavalier SFS, North Dakota: AN/FPQ-16, one face north
      lat_deg: 48.72
      lon_deg: -97.90
      alt_km: 0.49
      measurement: {model: range_az_el, noise_std: [0.03, 5.0e-4, 5.0e-4]}
      constraints: {kind: radar, max_range_km: 3300,
                    face: {azimuth_deg: 8, elevation_deg: 25, half_angle_deg: 60}}
    - name: cobra_dane              # Eareckson AS, Shemya, Alaska: AN/FPS-108, facing 319 deg
      lat_deg: 52.74
      lon_deg: 174.09
      alt_km: 0.07
      measurement: {model: range_az_el, noise_std: [0.02, 3.0e-4, 3.0e-4]}
      constraints: {kind: radar, max_range_km: 4600,
                    face: {azimuth_deg: 319, elevation_deg: 20, half_angle_deg: 60}}
    - name: space_fence             # Kwajalein Atoll, Marshall Islands: S-band, near zenith
      lat_deg: 8.72
      lon_deg: 167.73
      alt_km: 0.01
      measurement: {model: range_az_el, noise_std: [0.01, 2.0e-4, 2.0e-4]}
      constraints: {kind: radar, max_range_km: 3000,
                    face: {azimuth_deg: 0, elevation_deg: 90, half_angle_deg: 45}}
    - name: altair                  # Roi-Namur, Kwajalein: ALTAIR deep-space tracking dish
      lat_deg: 9.40
      lon_deg: 167.48
      alt_km: 0.01
      measurement: {model: range_az_el, noise_std: [0.02, 2.0e-4, 2.0e-4]}
      constraints: {kind: radar, max_range_km: 40000}
      slew_rate_deg_s: 1.0            # a tracking dish (representative)
      settle_s: 10
    - name: millstone               # Millstone Hill, Westford, Massachusetts: deep-space dish
      lat_deg: 42.62
      lon_deg: -71.49
      alt_km: 0.12
      measurement: {model: range_az_el, noise_std: [0.02, 2.0e-4, 2.0e-4]}
      constraints: {kind: radar, max_range_km: 40000}
      slew_rate_deg_s: 1.0            # a tracking dish (representative)
      settle_s: 10
    - name: holt_c_band             # Harold E. Holt, Exmouth, Australia: C-band radar
      lat_deg: -21.82
      lon_deg: 114.17
      alt_km: 0.01
      measurement: {model: range_az_el, noise_std: [0.02, 3.0e-4, 3.0e-4]}
      constraints: {kind: radar, max_range_km: 6000}
      slew_rate_deg_s: 1.0            # a tracking dish (representative)
      settle_s: 10
    - name: geodss_socorro          # GEODSS Socorro, New Mexico: optical, 2 arcsec
      lat_deg: 33.82
      lon_deg: -106.66
      alt_km: 1.51
      measurement: {model: ra_dec, noise_std: [1.0e-5, 1.0e-5]}
      constraints: {kind: optical}
      slew_rate_deg_s: 2.0            # a telescope mount (representative)
      settle_s: 15
    - name: geodss_maui             # GEODSS Maui, Haleakala, Hawaii
      lat_deg: 20.71
      lon_deg: -156.26
      alt_km: 3.06
      measurement: {model: ra_dec, noise_std: [1.0e-5, 1.0e-5]}
      constraints: {kind: optical}
      slew_rate_deg_s: 2.0            # a telescope mount (representative)
      settle_s: 15
    - name: geodss_diego_garcia     # GEODSS Diego Garcia, British Indian Ocean Territory
      lat_deg: -7.41
      lon_deg: 72.45
      alt_km: 0.0
      measurement: {model: ra_dec, noise_std: [1.0e-5, 1.0e-5]}
      constraints: {kind: optical}
      slew_rate_deg_s: 2.0            # a telescope mount (representative)
      settle_s: 15
    - name: sst_exmouth             # Space Surveillance Telescope, Exmouth, Australia
      lat_deg: -21.82
      lon_deg: 114.17
      alt_km: 0.05
      measurement: {model: ra_dec, noise_std: [5.0e-6, 5.0e-6]}
      constraints: {kind: optical}
      slew_rate_deg_s: 2.0            # a telescope mount (representative)
      settle_s: 15
    - name: mosss_moron             # Moron Optical Space Surveillance, Moron AB, Spain
      lat_deg: 37.17
      lon_deg: -5.61
      alt_km: 0.09
      measurement: {model: ra_dec, noise_std: [1.0e-5, 1.0e-5]}
      constraints: {kind: optical}
      slew_rate_deg_s: 2.0            # a telescope mount (representative)
      settle_s: 15
targets:
  count: 300                        # a seeded subset with the catalogue's mix of regimes
  tle_file: data/celestrak_active_20220808.tle.gz
  unpropagatable: skip              # decayed or bad element sets: left out and named | refuse
truth:
  propagator: sgp4
filter:
  dynamics: j2
  # Q covers what J2 leaves out of SGP4 (drag, lunisolar terms, the theory's short-period
  # terms), as in tle_catalogue_study.
  process_noise_diag: [2.5e-3, 2.5e-3, 2.5e-3, 1.0e-7, 1.0e-7, 1.0e-7]
  measurement_noise_diag: [0.1, 0.1, 0.1, 1.0e-6, 1.0e-6, 1.0e-6]   # unused: no full-state site
  initial_covariance_diag: [1, 1, 1, 1.0e-6, 1.0e-6, 1.0e-6]        # 1 km, 1 m/s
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
