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

from ssa_marl.envs.view import CatalogueView
from ssa_marl.policies import make_policy
from ssa_marl.policies.endgame import EndgamePlan, EndgamePolicy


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

    def _fill(
        self,
        plan: EndgamePlan,
        view: CatalogueView,
        allowed: np.ndarray,
        observations: Any,
        info: dict[str, Any],
    ) -> np.ndarray:
        masks = np.concatenate([np.ones((len(allowed), 1), bool), allowed], axis=1)  # may idle
        return self.learned.act_joint(observations, masks, info)
