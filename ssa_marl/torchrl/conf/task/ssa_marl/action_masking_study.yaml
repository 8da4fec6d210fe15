# A BenchMARL task (ssa_marl.torchrl.tasks.SSATask.ACTION_MASKING_STUDY): the bundled scenario
# and dotted overrides of its keys, e.g. {targets.count: 20}.
scenario: action_masking_study
overrides: {}
