# ssa_marl 0.4.0 (b43bd6a): sb3:train_run on the encoding study, N = 4, T = 30, seed 5
centralised:
  actions: [2, 2, 2, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    0, 0, 0, 0, 0, 0]
  measurements: 4
decentralised:
  actions: [2, 2, 2, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    0, 0, 0, 0, 0, 0]
  measurements: 4
