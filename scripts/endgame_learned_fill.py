"""``endgame``'s planned slots with a trained model for the sensors the plan leaves free: the
experiment of ``docs/benchmark.md`` ("Learning from endgame on masking-v1") that asks whether a
learned fill beats the planner's own (``fill=value``). A policy for the ``module:Class`` spec:

    PYTHONPATH=scripts .venv/bin/ssa-marl compare action_masking_study_corrected \\
        --policies endgame,endgame_learned_fill:LearnedFill --scheme centralised \\
        --episodes 10 --seed 5000 --workers 1 --out runs/endgame_learned_fill

``LearnedFill?model=DIR`` takes another model (a decentralised ``sb3`` run; default
``zoo/masking100_bc``). The free sensors choose with the model's masks less the targets the
plan takes now; two free sensors may choose one target.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ssa_marl.policies import make_policy
from ssa_marl.policies.endgame import EndgamePolicy
from ssa_marl.policies.heuristics import reachable
from ssa_marl.policies.planners import estimated_model


class LearnedFill(EndgamePolicy):
    """``endgame``'s slots of this step, then the model's choices for the free sensors."""

    name = "endgame_learned_fill"

    def __init__(self, model: str = "zoo/masking100_bc", **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.learned = make_policy(f"sb3:{model}")
        self.observation_settings = self.learned.observation_settings  # the model's own

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        super().reset(seed)
        self.learned.reset(seed)

    def act_joint(self, observations: Any, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        _, model = estimated_model(info, self.name)
        sensors = masks.shape[0]
        masks = np.stack([reachable(masks[m], {**info, "sensor": m}) for m in range(sensors)])
        actions = self.plan(model, masks).actions_now(sensors)
        free = actions == 0
        if free.any():
            allowed = masks.copy()
            allowed[:, actions[~free]] = False  # the plan's targets of this step
            allowed[~free] = False
            allowed[:, 0] = True  # a planned sensor's row is not read; a free one may idle
            actions[free] = self.learned.act_joint(observations, allowed, info)[free]
        return actions
