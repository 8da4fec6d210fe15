# A BenchMARL task (ssa_marl.torchrl.tasks.SSATask.ACTION_MASKING_STUDY_CORRECTED): the bundled scenario
# and dotted overrides of its keys, e.g. {targets.count: 20}.
scenario: action_masking_study_corrected
overrides: {}
