# A BenchMARL task (ssa_marl.torchrl.tasks.SSATask.COORDINATION_STUDY): the bundled scenario
# and dotted overrides of its keys, e.g. {targets.count: 20}.
scenario: coordination_study
overrides: {}
