# The dissertation's trained-policy results (../shared/reference/dissertation.txt), for
# scripts/dissertation_training.py. Benchmark rows are in scripts/reproduce.py.
table_4_2:  # Medians over 100 episodes: P(T) km^2, F_na %, F_ia %, F_wo %
  masking: [7.58e+3, 10.5, 0.0, 6.6]
  penalty_0.001: [2.39e+4, 0.0, 95.0, 0.0]
  penalty_0.01: [2.37e+4, 0.0, 94.8, 0.0]
  penalty_0.1: [2.37e+4, 0.0, 95.1, 0.0]
  penalty_0.2: [2.40e+4, 33.2, 63.7, 33.3]
  penalty_0.4: [2.45e+4, 100.0, 0.0, 100.0]
  penalty_0.6: [2.39e+4, 33.3, 63.8, 33.5]
  penalty_0.8: [2.40e+4, 66.7, 31.7, 66.5]
  penalty_1: [2.46e+4, 100.0, 0.0, 100.0]
  greedy: [3.31e+3, 3.2, 0.0, 0.0]
  random: [4.98e+3, 27.5, 0.0, 24.7]
table_6_1:  # Training performance, T = 200 (mean, std over the 720 trained agents)
  mean_return: [878.3, 81.6]
  delta_mean_return: [1.4, 16.0]
  mean_final_custody: [0.68, 0.12]
  mean_episode_length: [199.9, 0.7]
table_6_5_trained:  # mean F_fo, trained policy, per N
  {2: 0.27, 3: 0.31, 4: 0.31, 5: 0.37, 6: 0.39, 7: 0.41, 8: 0.39, 9: 0.41, 10: 0.45, 15: 0.46,
   20: 0.52, 25: 0.54, 30: 0.57, 35: 0.58, 40: 0.59}
table_6_6_trained:  # t_0.7 (mean, std), trained policy, per N
  {2: [145, 40], 3: [112, 54], 4: [160, 35], 5: [156, 30], 6: [149, 42], 7: [162, 36],
   8: [163, 43], 9: [150, 43], 10: [157, 44], 15: [124, 41], 20: [114, 36], 25: [104, 33],
   30: [89, 12], 35: [86, 12], 40: [84, 8]}
table_c_5_trained:  # t_0.9 (mean, std), trained policy, per N
  {2: [145, 40], 3: [112, 54], 4: [105, 47], 5: [109, 53], 6: [96, 47], 7: [82, 38], 8: [77, 34],
   9: [88, 44], 10: [116, 48], 15: [70, 24], 20: [69, 9], 25: [64, 8], 30: [66, 6], 35: [62, 5]}
