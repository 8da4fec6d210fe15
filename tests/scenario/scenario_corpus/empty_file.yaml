# Malformed scenario (tests/test_scenario.py): no YAML document at all.
