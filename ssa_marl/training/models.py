"""The Stable-Baselines3 model of a training configuration: the algorithm classes that train
and load models (:func:`algorithm_class`) and a new, untrained model of a
:class:`~ssa_marl.training.config.TrainConfig` on a vector env (:func:`build_model`), with its
policy network (:mod:`ssa_marl.training.networks`, :mod:`ssa_marl.training.autoregressive`,
:mod:`ssa_marl.training.recurrent`). Training (:mod:`ssa_marl.training.train`) and loading a
run's weights (:mod:`ssa_marl.training.loading`) both build models here.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

import torch

from ssa_marl.envs.observations import ObservationBuilder
from ssa_marl.errors import PolicyError
from ssa_marl.scenario import Scenario
from ssa_marl.training.config import ALGORITHMS, TrainConfig

if TYPE_CHECKING:  # Stable-Baselines3 is imported when a model is built, not with this module
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm


def algorithm_class(name: str) -> type[OnPolicyAlgorithm]:
    """The Stable-Baselines3 class that trains and loads an algorithm (imported on demand).

    Args:
        name: an ``ssa-marl train --algo`` name of :data:`ALGORITHMS`.

    Returns:
        The algorithm class: SB3's ``PPO``, sb3-contrib's ``MaskablePPO`` or
        :class:`~ssa_marl.training.recurrent.MaskableRecurrentPPO`.

    Raises:
        PolicyError: an unknown name.

    Example:
        >>> algorithm_class("maskable_ppo").__name__
        'MaskablePPO'
        >>> algorithm_class("dqn")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: unknown algorithm 'dqn'; allowed: ppo, maskable_ppo, ...
    """
    if name not in ALGORITHMS:
        raise PolicyError(f"unknown algorithm {name!r}; allowed: {', '.join(ALGORITHMS)}")
    module, _, attr = ALGORITHMS[name].partition(":")
    return getattr(importlib.import_module(module), attr)


def build_model(config: TrainConfig, vec, seed: int, scenario: Scenario):
    """A new model of ``config`` on ``vec`` with the resolved hyper-parameters: the policy
    ``MlpPolicy`` (an MLP of ``net_arch``), the FC -> LSTM network ``MlpLstmPolicy`` of the
    recurrent algorithm, :class:`~ssa_marl.training.networks.TargetScoringPolicy`
    (``net="target_scoring"``), :class:`~ssa_marl.training.autoregressive.ConflictFreePolicy`
    (``net="autoregressive"``) or :class:`~ssa_marl.training.networks.StateCriticPolicy`
    (``critic="state"``), on the CPU.

    Args:
        config: the run's configuration.
        vec: the VecEnv of the run (:func:`~ssa_marl.training.vec_env.make_vec_env`).
        seed: the model's seed.
        scenario: the resolved scenario (for the observation layout).

    Returns:
        The model, an instance of ``algorithm_class(config.algo)``, not trained.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.training.vec_env import make_vec_env
        >>> config = TrainConfig("action_masking_study_corrected", "decentralised",
        ...                      overrides={"targets.count": 4, "horizon_steps": 5},
        ...                      net="target_scoring", hyper={"net_arch": [8]})
        >>> scenario = load_scenario(config.scenario, config.overrides)
        >>> model = build_model(config, make_vec_env(scenario, scheme="decentralised"), 0,
        ...                     scenario)
        >>> type(model).__name__, type(model.policy).__name__, model.n_steps
        ('MaskablePPO', 'TargetScoringPolicy', 1024)
    """
    hyper = dict(config.resolved_hyper)
    activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[hyper.pop("activation")]
    policy_kwargs = {"net_arch": hyper.pop("net_arch"), "activation_fn": activation}
    hyper.pop("rollout_steps")
    hyper["n_steps"] = config.n_steps()
    policy: str | type = "MlpPolicy"
    masked = config.algo != "ppo"
    if "lstm_hidden_size" in hyper:  # the recurrent algorithm: FC -> LSTM -> mask (Fig. 5.2)
        from ssa_marl.training.recurrent_policy import FCFeatures

        policy = "MlpLstmPolicy"
        policy_kwargs = {
            "features_extractor_class": FCFeatures,
            "features_extractor_kwargs": {"layers": policy_kwargs["net_arch"],
                                          "activation": activation},
            "net_arch": [],
            "lstm_hidden_size": hyper.pop("lstm_hidden_size"),
        }  # fmt: skip
    elif config.net == "autoregressive":  # the conflict-free joint action (centralised)
        from ssa_marl.training import autoregressive, layouts

        policy = autoregressive.ConflictFreePolicy
        policy_kwargs["layout"] = layouts.layout_spec(
            scenario.observation, scenario.num_sensors, "state", False
        )
    elif config.net == "target_scoring":
        from ssa_marl.training import layouts, networks

        policy = networks.TargetScoringPolicy if masked else networks.TargetScoringPPOPolicy
        view = "state" if config.scheme == "centralised" else "agent"
        policy_kwargs["layout"] = layouts.layout_spec(
            scenario.observation, scenario.num_sensors, view, config.agent_id, config.critic
        )
    elif config.critic == "state":
        from ssa_marl.training import networks

        policy = networks.StateCriticPolicy if masked else networks.StateCriticPPOPolicy
        state_size = ObservationBuilder(
            scenario.observation, scenario.num_targets, scenario.num_sensors
        ).state_size
        policy_kwargs["actor_size"] = vec.observation_space.shape[0] - state_size
    return algorithm_class(config.algo)(
        policy, vec, policy_kwargs=policy_kwargs, seed=seed, device="cpu", verbose=0, **hyper
    )
