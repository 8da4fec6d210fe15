# Malformed scenario (tests/test_scenario.py): a list instead of a mapping.
- name: corpus_base
- time_step_s: 100
