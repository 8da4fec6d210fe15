# A sweep that runs in about a minute on a laptop: two learning rates x two catalogue sizes of
# the corrected encoding study, 2,000 steps each, then the best per size against greedy and
# random. The format is in docs/scaling.md.
#   ssa-marl sweep tiny --out runs/tiny_sweep
name: tiny
train:
  scenario: environment_encoding_study_corrected
  scheme: centralised
  algo: maskable_ppo
  timesteps: 2000
  hyper: {rollout_steps: 500, batch_size: 100, n_epochs: 2}
  overrides: {horizon_steps: 50}
grid:
  hyper.learning_rate: [1.0e-4, 3.0e-4]
  set.targets.count: [5, 10]
select:
  group_by: [set.targets.count]
validation:
  episodes: 10
  seed: 1000
