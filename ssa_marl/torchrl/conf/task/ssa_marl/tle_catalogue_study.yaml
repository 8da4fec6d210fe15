# A BenchMARL task (ssa_marl.torchrl.tasks.SSATask.TLE_CATALOGUE_STUDY): the bundled scenario
# and dotted overrides of its keys, e.g. {targets.count: 20}.
scenario: tle_catalogue_study
overrides: {}
