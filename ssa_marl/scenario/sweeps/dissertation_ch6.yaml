# The dissertation's Chapter 6 training grid (Sec. 5.7, Table 5.9) and validation (Sec. 5.8):
# 48 network configurations x 15 catalogue sizes x 2 horizons = 1,440 trials of 80,000 steps
# (20 iterations x 4,000, Table 5.10), masked recurrent PPO in the encoding study (one sensor,
# so the centralised scheme is the one agent). Training ends an episode when every target is
# lost (Sec. 6.2.1); the validation runs the whole horizon. As Chapter 6, only the T = 200
# groups are validated (the best trial per catalogue size against greedy and random).
#   ssa-marl sweep dissertation_ch6 --out runs/ch6 --backend ray --address auto
# The extrapolated cost on one machine is in docs/scaling.md.
name: dissertation_ch6
train:
  scenario: environment_encoding_study
  scheme: centralised
  algo: maskable_recurrent_ppo
  preset: dissertation_ch5
  timesteps: 80000
  overrides: {filter.square_root: dissertation, terminate_when_all_lost: true}
grid:
  hyper.learning_rate: [1.0e-5, 1.0e-6]
  hyper.activation: [tanh, relu]
  hyper.net_arch: [[50], [100], [250], [250, 50], [100, 50], [250, 100]]
  hyper.lstm_hidden_size: [32, 64]
  set.targets.count: [2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 20, 25, 30, 35, 40]
  set.horizon_steps: [100, 200]
select:
  group_by: [set.targets.count, set.horizon_steps]
  metric: return
validation:
  episodes: 100
  seed: 1000
  baselines: [greedy, random]
  overrides: {terminate_when_all_lost: false}
  only: {set.horizon_steps: 200}
