"""Collection of the doctests in the package: the folders of an optional extra that is not
installed are skipped, as their tests are."""

import importlib.util

collect_ignore = ["policies"]  # the 0.4 import path: a link to ssa_marl/policies
if importlib.util.find_spec("stable_baselines3") is None:  # the train extra
    collect_ignore.append("ssa_marl/training")
if importlib.util.find_spec("ray") is None:  # the ray extra
    collect_ignore.append("ssa_marl/rllib")
