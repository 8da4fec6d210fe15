# A BenchMARL task (ssa_marl.torchrl.tasks.SSATask.MIXED_SENSOR_NETWORK): the bundled scenario
# and dotted overrides of its keys, e.g. {targets.count: 20}.
scenario: mixed_sensor_network
overrides: {}
