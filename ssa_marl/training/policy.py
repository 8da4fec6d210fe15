"""Trained Stable-Baselines3 models as tasking policies (``sb3:PATH``), and the layout of a
training directory (its files and their loading: :mod:`ssa_marl.training.loading`; the forward
pass: :mod:`ssa_marl.training.logits`).

``ssa-marl train ... --out DIR`` leaves ``DIR/model.zip``, ``DIR/train.yaml`` (the resolved
scenario, scheme, algorithm, hyper-parameters, seeds and versions) and ``DIR/checkpoints/``.
``sb3:DIR`` (or ``sb3:DIR/model.zip``, or a checkpoint ``.zip``) loads the model together with
``train.yaml``, so the policy knows the observation settings it was trained on:

* a model trained **decentralised** (one shared per-sensor policy) runs in both schemes; in the
  centralised one it decides every sensor from ``info["agent_observations"]``;
* a model trained **centralised** (the joint ``MultiDiscrete`` action) runs only centralised;
* it observes what it was trained to observe: the episode runners build its observations from
  the world with the training run's observation settings
  (:attr:`~ssa_marl.policies.base.Policy.observation_settings`), so it runs on a scenario that
  observes other features, beside heuristics and other models;
* a scenario of other spaces (another catalogue size or number of sensors for a fixed-size MLP)
  is refused with a :class:`~ssa_marl.errors.PolicyError` naming both; a ``target_scoring``
  network runs at any catalogue size (only the number of sensors, where its inputs depend on
  it, must match).

Every sensor of a step (of every episode of a batch) is decided in one forward pass
(:meth:`SB3Policy.act_each`, :meth:`SB3Policy.act_joint_each`).

Actions are chosen from the policy network's logits with the mask applied (masked logits set to
``-inf``): ``deterministic=true`` (the default) takes the most probable allowed action,
``false`` samples with the policy's seeded generator (``sb3:DIR?deterministic=false``). A model
trained without masks (plain PPO) is masked the same way at evaluation, unless ``masked=false``
(the dissertation's penalty policies act unmasked: their masked requests are then refused or,
with ``masks.enforce: false``, executed and penalised). A recurrent model
(``maskable_recurrent_ppo``) keeps its LSTM state across the steps of an episode (one state per
instance: per sensor in the decentralised scheme) and starts afresh at ``reset``. torch runs on
the CPU with ``threads`` threads (default 1).

>>> from ssa_marl.policies import make_policy
>>> policy = make_policy("sb3:zoo/encoding10_ts")  # a bundled model (decentralised)
>>> policy.run.scheme, policy.centralised_only, policy.size_free
('decentralised', False, True)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.errors import PolicyError
from ssa_marl.policies.base import Policy, distinct_choice, masked_choice, observed_scenario
from ssa_marl.scenario import Observation
from ssa_marl.training.config import SIZE_FREE_NETWORKS
from ssa_marl.training.layouts import appends_state
from ssa_marl.training.loading import TrainedRun, load_model
from ssa_marl.training.logits import policy_logits, recurrent_logits
from ssa_marl.training.numpy_actor import NumpyActor

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


class SB3Policy(Policy):
    """A model trained by ``ssa-marl train`` as a tasking policy (the spec ``sb3:PATH``): it
    observes with the training run's observation settings, checks a scenario against the
    model's spaces, and picks the most probable allowed action (or samples the masked softmax).

    Args:
        path: a training directory, a weights or model file in one, or ``zoo/NAME`` (a
            bundled model); see :meth:`TrainedRun.from_path`.
        deterministic: take the most probable allowed action; ``False`` samples the masked
            softmax with the policy's seeded generator.
        masked: apply the action masks; ``False`` lets a model trained without masks request
            masked actions (the dissertation's penalty policies).
        threads: torch threads (CPU).
        trust: allow a pickled SB3 ``.zip`` without weights beside it (a file from elsewhere;
            loading it can run code).
        numpy: act with a numpy copy of a target-scoring network
            (:class:`~ssa_marl.training.numpy_actor.NumpyActor`, the same logits to float32
            round-off, several times faster at acting's batch sizes); ``False``: torch's
            forward pass. Other networks always act with torch.

    Raises:
        PolicyError: ``path`` is no training run, a pickle without ``trust``, or
            ``deterministic``, ``masked``, ``trust`` or ``numpy`` is not a boolean.

    Example:
        >>> import ssa_marl
        >>> policy = SB3Policy("zoo/encoding10_ts")
        >>> scenario = ssa_marl.load_scenario("environment_encoding_study_corrected",
        ...                                   overrides={"targets.count": 4})
        >>> policy.check(scenario, "decentralised")  # target scoring: any catalogue size
        >>> env = ssa_marl.parallel_env(scenario)
        >>> observations, infos = env.reset(seed=0)
        >>> obs = observations["sensor_0"]
        >>> action = policy.act(obs["observation"], obs["action_mask"] > 0, infos["sensor_0"])
        >>> bool(obs["action_mask"][action])
        True
    """

    name = "sb3"
    reads_catalogue = False  # its observations only

    def __init__(
        self,
        path: str,
        deterministic: bool = True,
        masked: bool = True,
        threads: int = 1,
        trust: bool = False,
        numpy: bool = True,
    ) -> None:
        super().__init__()
        for name, value in (("deterministic", deterministic), ("masked", masked),
                            ("trust", trust), ("numpy", numpy)):  # fmt: skip
            if not isinstance(value, bool):
                raise PolicyError(f"sb3:{path}: {name} must be true or false, got {value!r}")
        self.path = path
        self.deterministic = deterministic
        self.masked = masked
        self.run = TrainedRun.from_path(path, trust)
        self.model = load_model(self.run, threads)
        self.recurrent = hasattr(self.model.policy, "lstm_actor")
        self.actor = NumpyActor.of(self.model.policy) if numpy else None
        self.observation_settings = Observation.model_validate(
            self.run.config["scenario"]["observation"]
        )
        self._state: tuple[Any, Any] | None = None  # LSTM state, kept across an episode

    def reset(self, seed=None) -> None:
        """Start an episode: reseed the sampling generator with ``seed`` and forget the LSTM
        state (recurrent models)."""
        super().reset(seed)
        self._state = None

    @property
    def centralised_only(self) -> bool:  # type: ignore[override]  # Policy's is a class attribute
        """Whether the model was trained centralised (it then decides every sensor at once)."""
        return self.run.scheme == "centralised"

    @property
    def size_free(self) -> bool:
        """Whether the network runs at any catalogue size (``--net target_scoring`` or
        ``autoregressive``)."""
        return self.run.config.get("net", "mlp") in SIZE_FREE_NETWORKS

    @property
    def conflict_free(self) -> bool:
        """Whether the model has the conflict-free joint action (``--net autoregressive``): its
        sensors choose in turn among the targets the others left (:func:`distinct_choice`)."""
        return self.run.config.get("net", "mlp") == "autoregressive"

    # -- compatibility ------------------------------------------------------------------------

    def expected_spaces(self, scenario) -> tuple[tuple[int, ...], list[int]]:
        """The observation shape and action sizes the model would take on ``scenario``.

        Args:
            scenario: a :class:`~ssa_marl.scenario.Scenario`.

        Returns:
            ``(observation shape, action sizes)``: the state ``(G,)`` and ``[N + 1] * M``
            centralised; the agent's vector ``(D,)`` (with the sensor id and the state as
            trained) and ``[N + 1]`` decentralised.
        """
        from ssa_marl.envs.observations import ObservationBuilder

        n, m = scenario.num_targets, scenario.num_sensors
        builder = ObservationBuilder(scenario.observation, n, m)
        if self.run.scheme == "centralised":
            return (builder.state_size,), [n + 1] * m
        size = builder.agent_size + (m if self.run.agent_id else 0)
        if appends_state(self.run.config.get("critic", "local")):  # the state follows
            size += builder.state_size
        return (size,), [n + 1]

    def model_spaces(self) -> tuple[tuple[int, ...], list[int]]:
        """The observation shape and action sizes the model was trained with.

        Returns:
            ``(observation shape, action sizes)`` of the model's spaces.
        """
        space = self.model.action_space
        sizes = [int(space.n)] if hasattr(space, "n") else [int(k) for k in space.nvec]
        return tuple(self.model.observation_space.shape), sizes

    def check(self, scenario, scheme: str) -> None:
        """Refuse a scenario the model cannot run: other spaces (in the model's own observation
        settings), or (target-scoring network) another number of sensors where its inputs
        depend on it.

        Args:
            scenario: the :class:`~ssa_marl.scenario.Scenario` to run.
            scheme: the scheme to run it in (a centralised model refuses to :meth:`act`).

        Raises:
            PolicyError: the scenario does not match the training run; names both.
        """
        trained = self.run.config.get("scenario", {})
        trained_obs = trained.get("observation")
        observed = observed_scenario(self, scenario, f"sb3:{self.path}")
        model_obs, model_actions = self.model_spaces()
        obs_shape, actions = self.expected_spaces(observed)
        problems = []
        if self.size_free:  # the same weights score any number of targets
            trained_sensors = len(trained.get("sensors", {}).get("sites", []))
            needs_sensors = (
                self.run.scheme == "centralised"
                or self.run.agent_id
                or ((trained_obs or {}).get("share_other_sensors", False))
            )
            if needs_sensors and trained_sensors != scenario.num_sensors:
                problems.append(
                    f"sensors: trained with M = {trained_sensors}, the scenario has M = "
                    f"{scenario.num_sensors} (this model's inputs depend on M)"
                )
        elif (model_obs, model_actions) != (obs_shape, actions):
            t_sensors = len(trained.get("sensors", {}).get("sites", [])) or "?"
            t_targets = trained.get("targets", {}).get("count", "?")
            problems.append(
                f"spaces: the model takes observations {model_obs} and actions {model_actions} "
                f"(trained with N = {t_targets} targets, M = {t_sensors} sensors); the scenario "
                f"gives observations {obs_shape} and actions {actions} (N = "
                f"{scenario.num_targets}, M = {scenario.num_sensors})"
            )
        if problems:
            raise PolicyError(
                f"sb3:{self.path} (trained on {trained.get('name', '?')!r}, "
                f"{self.run.scheme}) does not match scenario {scenario.name!r}: "
                + "; ".join(problems)
            )

    # -- acting -------------------------------------------------------------------------------

    @classmethod
    def act_each(cls, policies, observations, masks, infos) -> np.ndarray:
        """The decisions of several instances of this model (the sensors of the decentralised
        scheme, of one or more episodes) in one forward pass: row ``k`` is what
        ``policies[k].act(observations[k], masks[k], infos[k])`` decides.

        Args:
            policies: ``[B]`` instances of one spec.
            observations: ``[B, D]`` their observation vectors.
            masks: ``[B, N + 1]`` bool.
            infos: ``[B]`` their infos (``"sensor"``, for the one-hot id).

        Returns:
            ``[B]`` int64 actions.

        Raises:
            PolicyError: the model was trained centralised (it has no per-sensor decision).
        """
        lead = policies[0]
        if lead.centralised_only:
            raise PolicyError(f"sb3:{lead.path} was trained centralised: it has no act()")
        sensors = np.array([int(info.get("sensor", 0)) for info in infos], np.int64)
        logits = _forward(policies, np.ones(len(policies), np.int64),
                          lead._with_id(np.asarray(observations), sensors), masks)  # fmt: skip
        return _choose(policies, np.ones(len(policies), np.int64), logits, masks)

    @classmethod
    def act_joint_each(cls, policies, observations, masks, infos) -> np.ndarray:
        """The joint decisions of several instances (one per episode of a batch, the centralised
        scheme) in one forward pass: a centralised model reads the states ``observations``, a
        decentralised one every sensor's vector of each ``info["agent_observations"]``.

        Args:
            policies: ``[B]`` instances of one spec.
            observations: ``[B, S]`` the global states.
            masks: ``[B, M, N + 1]`` bool.
            infos: ``[B]`` the tasker's infos (``"agent_observations"`` ``[M, D]``).

        Returns:
            ``[B, M]`` int64 actions.
        """
        lead, masks = policies[0], np.asarray(masks, dtype=bool)
        count, m = masks.shape[:2]
        per_policy = np.full(count, m, np.int64)  # action rows of each instance
        if lead.centralised_only:
            logits = _forward(policies, np.ones(count, np.int64), np.asarray(observations), masks)
        else:
            vectors = np.concatenate([np.asarray(info["agent_observations"]) for info in infos])
            sensors = np.tile(np.arange(m), count)
            logits = _forward(policies, per_policy, lead._with_id(vectors, sensors), masks)
        if lead.conflict_free:
            return _choose_distinct(policies, logits.reshape(masks.shape), masks)
        flat = masks.reshape(count * m, -1)
        return _choose(policies, per_policy, logits.reshape(flat.shape), flat).reshape(count, m)

    def _with_id(self, observations: np.ndarray, sensors: np.ndarray) -> np.ndarray:
        """The vectors ``[B, D]`` followed by their sensors' one-hot ids where the model
        was trained with them (``--agent-id``)."""
        if not self.run.agent_id:
            return observations
        ids = np.eye(self.num_sensors, dtype=np.float32)[sensors]
        return np.concatenate([observations, ids], axis=1)

    @property
    def num_sensors(self) -> int:
        """``M`` of the scenario the model was trained on."""
        return len(self.run.config["scenario"]["sensors"]["sites"])

    def act(self, observation, mask, info) -> int:
        """One sensor's action from its observation vector ``[D]`` and mask ``[N + 1]``
        (``info["sensor"]`` says which sensor, for the one-hot id); raises
        :class:`~ssa_marl.errors.PolicyError` for a model trained centralised."""
        return int(self.act_each([self], np.asarray(observation)[None], mask[None], [info])[0])

    def act_joint(self, observations, masks: np.ndarray, info) -> np.ndarray:
        """Every sensor's action ``[M]`` from the masks ``[M, N + 1]``: a centralised model
        reads the state ``observations``, a decentralised one each sensor's vector of
        ``info["agent_observations"]`` (in one batch)."""
        return self.act_joint_each(
            [self], np.asarray(observations)[None], np.asarray(masks)[None], [info]
        )[0]


def _forward(
    policies: list[SB3Policy], rows_of: np.ndarray, inputs: np.ndarray, masks: np.ndarray
) -> np.ndarray:
    """The logits of ``inputs [R, D]`` in one forward pass, instance ``k`` owning ``rows_of[k]``
    consecutive rows (of a recurrent model: its LSTM state, carried to its next step); a
    target-scoring model scores only what ``masks`` (``[R, K]`` however shaped) allows."""
    lead = policies[0]
    if lead.actor is not None:
        allowed = np.asarray(masks, bool).reshape(len(inputs), -1) if lead.masked else None
        return lead.actor.logits(inputs, allowed)
    if not lead.recurrent:
        return policy_logits(lead.model.policy, inputs)
    import torch

    lstm = lead.model.policy.lstm_actor
    state = None
    if any(p._state is not None for p in policies):  # a fresh instance starts from zeros
        held = [p._state or (torch.zeros(lstm.num_layers, int(r), lstm.hidden_size),) * 2
                for p, r in zip(policies, rows_of, strict=True)]  # fmt: skip
        state = (torch.cat([h for h, _ in held], dim=1), torch.cat([c for _, c in held], dim=1))
    logits, (hidden, cell) = recurrent_logits(lead.model.policy, inputs, state)
    start = 0
    for p, r in zip(policies, rows_of.tolist(), strict=True):
        p._state = (hidden[:, start : start + r], cell[:, start : start + r])
        start += r
    return logits


def _choose(
    policies: list[SB3Policy], rows_of: np.ndarray, logits: np.ndarray, masks: np.ndarray
) -> np.ndarray:
    """The masked choice of each logits row ``[R, K]``, instance ``k`` drawing its
    ``rows_of[k]`` consecutive rows with its own generator (as its own call would)."""
    lead = policies[0]
    masks = np.asarray(masks, bool) if lead.masked else np.ones(logits.shape, bool)
    if lead.deterministic:
        return masked_choice(logits, masks, True, lead.rng)
    rngs = [p.rng for p, r in zip(policies, rows_of, strict=True) for _ in range(int(r))]
    return masked_choice(logits, masks, False, rngs)


def _choose_distinct(
    policies: list[SB3Policy], logits: np.ndarray, masks: np.ndarray
) -> np.ndarray:
    """The conflict-free joint choices ``[B, M]`` of logits ``[B, M, K]`` (one joint action per
    instance, drawn with its own generator), as the model's distribution makes them."""
    lead = policies[0]
    masks = masks if lead.masked else np.ones(logits.shape, bool)
    rng = lead.rng if lead.deterministic else [p.rng for p in policies]
    return distinct_choice(logits, masks, lead.deterministic, rng)
