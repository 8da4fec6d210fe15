# A BenchMARL task (ssa_marl.torchrl.tasks.SSATask.ENVIRONMENT_ENCODING_STUDY): the bundled scenario
# and dotted overrides of its keys, e.g. {targets.count: 20}.
scenario: environment_encoding_study
overrides: {}
