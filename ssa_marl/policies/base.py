"""The policy interface.

A policy decides for one sensor (:meth:`Policy.act`) and/or for the whole network
(:meth:`Policy.act_joint`). ``mask`` is a boolean array over the actions (index 0 = null,
``n + 1`` = target ``n``); ``info`` is what the environment gives, unchanged:

* :meth:`act`: the parallel env's ``infos[agent]``, whose ``"view"`` is a
  :class:`~ssa_marl.envs.view.CatalogueView` of *estimated* quantities (never the truth) and whose
  ``"sensor"`` is the index ``m`` the decision is for;
* :meth:`act_joint`: the centralised tasker's info, with the same ``"view"`` and
  ``"agent_observations"`` (``[M, D]``, every agent's observation vector).

So ``GreedyPolicy().act(obs["observation"], obs["action_mask"] > 0, infos[agent])`` works on
a raw ``parallel_env`` step. Decentralised scheme: one instance per sensor, each calling
:meth:`act` with that sensor's observation and mask. Centralised scheme: one instance calling
:meth:`act_joint` with every sensor's mask ``[M, N + 1]`` (the default calls :meth:`act` per
sensor with that sensor's observation vector and ``info["sensor"] = m``).

The episode runners (:mod:`ssa_marl.experiments.episodes`) ask every instance of a step at once,
through :meth:`Policy.act_each` (the sensors of the decentralised scheme, of every episode of a
batch) and :meth:`Policy.act_joint_each` (the centralised scheme): by default one call per
instance, and one forward pass for a trained model. A policy with its own
:attr:`Policy.observation_settings` (a trained model's) is given observations built from the
world with those settings, whatever the scenario's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.errors import PolicyError, ScenarioError
from ssa_marl.scenario import Observation, Scenario, load_scenario

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

__all__ = [
    "Policy",
    "argmax_random_tie",
    "distinct_choice",
    "masked_choice",
    "observed_scenario",
]


class Policy:
    """The base class of tasking policies: override :meth:`act` (one sensor's decision) and/or
    :meth:`act_joint` (the whole network's); the default :meth:`act_joint` calls :meth:`act`
    for each sensor in turn. :meth:`reset` seeds :attr:`rng`, which every random choice of
    the policy must use.

    Attributes:
        name: the policy's registry name (``"greedy"``, ...).
        centralised_only: ``True`` for a policy that cannot decide for one sensor alone (it
            chooses the joint action; the decentralised scheme refuses it).
        observation_settings: the observation settings the policy reads (a trained model's,
            from its training run), or ``None`` (the default) for the scenario's own. The
            episode runners build its observations from the world with them, so a model runs on
            a scenario that observes other features, beside heuristics and other models.
        reads_catalogue: whether the policy reads the info's ``"view"`` (the heuristics do;
            a trained model reads only its observations, and the runners then build no view).
        rng: the policy's ``numpy.random.Generator``.

    Example:
        >>> import numpy as np
        >>> class FirstAllowed(Policy):
        ...     name = "first_allowed"
        ...     def act(self, observation, mask, info):
        ...         return int(np.flatnonzero(mask)[0])
        >>> policy = FirstAllowed()
        >>> policy.reset(seed=0)
        >>> policy.act(None, np.array([False, False, True]), {})
        2
        >>> policy.act_joint(None, np.array([[True, False], [False, True]]), {}).tolist()
        [0, 1]
    """

    name = "policy"
    centralised_only = False  # True: cannot decide for one sensor alone
    observation_settings: Observation | None = None  # None: the scenario's observation
    reads_catalogue = True  # reads info["view"]

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start an episode: a new :attr:`rng` from ``seed``, which drives every random choice
        of the policy (``None``: seeded by the OS)."""
        self.rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray, mask: np.ndarray, info: dict[str, Any]) -> int:
        """One sensor's action.

        Args:
            observation: ``[D]`` the agent's ``"observation"`` vector.
            mask: ``[N + 1]`` bool, the allowed actions (index 0 the null action, ``n + 1``
                target ``n``).
            info: the agent's info from the environment (``"view"``, ``"sensor"``, ...).

        Returns:
            The action, an int in ``0..N``.

        Raises:
            NotImplementedError: the policy does not decide for a single sensor (the base
                class's; override it).
        """
        raise NotImplementedError(f"{self.name} does not decide for a single sensor")

    def check(self, scenario, scheme: str) -> None:
        """Refuse a scenario or scheme this policy cannot run (e.g. a trained model of another
        observation size); the default accepts everything.

        Args:
            scenario: the :class:`~ssa_marl.scenario.Scenario` to be run.
            scheme: ``"decentralised"`` or ``"centralised"``.

        Raises:
            PolicyError: the policy cannot run it.
        """

    def act_joint(self, observations: Any, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """Every sensor's action at once (the centralised scheme).

        Args:
            observations: the tasker's observation (its global state), used as every
                sensor's observation when ``info`` has no ``"agent_observations"``.
            masks: ``[M, N + 1]`` bool, each sensor's allowed actions.
            info: the centralised tasker's info (``"view"``, ``"agent_observations"``
                ``[M, D]``, ...).

        Returns:
            ``[M]`` int64 actions; by default :meth:`act` of each sensor ``m`` with its row of
            ``agent_observations``, its mask and ``info["sensor"] = m``.
        """
        agents = info.get("agent_observations")
        return np.array(
            [
                self.act(
                    observations if agents is None else agents[m], masks[m], {**info, "sensor": m}
                )
                for m in range(len(masks))
            ],
            dtype=np.int64,
        )

    @classmethod
    def act_each(
        cls,
        policies: Sequence[Policy],
        observations: np.ndarray,
        masks: np.ndarray,
        infos: Sequence[dict[str, Any]],
    ) -> np.ndarray:
        """The decisions of several instances of one policy spec at once: row ``k`` is
        ``policies[k].act(observations[k], masks[k], infos[k])`` (the sensors of the
        decentralised scheme, of one or more episodes). The default calls :meth:`act` of each;
        a trained model overrides it with one forward pass (the same decisions).

        Args:
            policies: ``[B]`` instances of this class, built from one spec.
            observations: ``[B, D]`` their observation vectors.
            masks: ``[B, N + 1]`` bool, their allowed actions.
            infos: ``[B]`` their infos (``"sensor"`` says which sensor each decides for).

        Returns:
            ``[B]`` int64 actions.

        Example:
            >>> import numpy as np
            >>> from ssa_marl.policies import NullPolicy
            >>> masks = np.ones((2, 3), bool)
            >>> NullPolicy.act_each([NullPolicy(), NullPolicy()], np.zeros((2, 1)), masks,
            ...                     [{}, {}]).tolist()
            [0, 0]
        """
        return np.array(
            [p.act(o, m, i) for p, o, m, i in zip(policies, observations, masks, infos,
                                                   strict=True)],
            dtype=np.int64,
        )  # fmt: skip

    @classmethod
    def act_joint_each(
        cls,
        policies: Sequence[Policy],
        observations: np.ndarray,
        masks: np.ndarray,
        infos: Sequence[dict[str, Any]],
    ) -> np.ndarray:
        """The joint decisions of several instances of one policy spec at once (the centralised
        scheme, one instance per episode of a batch): row ``b`` is
        ``policies[b].act_joint(observations[b], masks[b], infos[b])``. The default calls
        :meth:`act_joint` of each; a trained model overrides it with one forward pass.

        Args:
            policies: ``[B]`` instances of this class, built from one spec.
            observations: ``[B, S]`` the tasker's observations (global states).
            masks: ``[B, M, N + 1]`` bool, each sensor's allowed actions.
            infos: ``[B]`` the tasker's infos (``"view"``, ``"agent_observations"``, ...).

        Returns:
            ``[B, M]`` int64 actions.
        """
        return np.array(
            [np.asarray(p.act_joint(o, m, i))
             for p, o, m, i in zip(policies, observations, masks, infos, strict=True)],
            dtype=np.int64,
        ).reshape(len(policies), -1)  # fmt: skip


def observed_scenario(policy: Any, scenario: Scenario, label: str | None = None) -> Scenario:
    """The scenario as a policy observes it: its ``observation`` section replaced by the
    policy's :attr:`~Policy.observation_settings` (validated with the rest of the scenario), or
    the scenario itself for a policy without its own.

    Args:
        policy: a policy instance.
        scenario: the scenario it is to run.
        label: the policy's name in the message (its spec); ``policy.name`` by default.

    Returns:
        The scenario the policy's observations are built from.

    Raises:
        PolicyError: the policy's observation settings do not fit the scenario (e.g. custody
            features on a scenario without ``custody_threshold_km2``).

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study_corrected")
        >>> policy = Policy()
        >>> observed_scenario(policy, scenario) is scenario
        True
        >>> policy.observation_settings = Observation(features=["covariance_trace"])
        >>> observed_scenario(policy, scenario).observation.features
        ('covariance_trace',)
        >>> policy.observation_settings = Observation(features=["custody"])
        >>> observed_scenario(policy, scenario)
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: policy 'policy' observes ... which does not fit scenario ...
    """
    settings = getattr(policy, "observation_settings", None)
    if settings is None or settings == scenario.observation:
        return scenario
    observation = settings.model_dump(mode="json")
    try:
        return load_scenario({**scenario.to_dict(), "observation": observation})
    except ScenarioError as exc:
        raise PolicyError(
            f"policy {label or getattr(policy, 'name', type(policy).__name__)!r} observes "
            f"{observation}, which does not fit scenario {scenario.name!r}: {exc}"
        ) from None


def argmax_random_tie(values: np.ndarray, rng: np.random.Generator) -> int:
    """The index of the largest value, ties broken uniformly at random.

    Args:
        values: ``[K]`` values (``-inf`` for excluded entries).
        rng: draws among tied entries (not used when the maximum is unique).

    Returns:
        An index in ``0..K-1``.

    Example:
        >>> import numpy as np
        >>> rng = np.random.default_rng(0)
        >>> argmax_random_tie(np.array([1.0, 3.0, 2.0]), rng)
        1
        >>> sorted({argmax_random_tie(np.array([3.0, 1.0, 3.0]), rng) for _ in range(20)})
        [0, 2]
    """
    best = np.flatnonzero(values == values.max())
    return int(best[0] if best.size == 1 else rng.choice(best))


def masked_choice(
    logits: np.ndarray,
    masks: np.ndarray,
    deterministic: bool,
    rng: np.random.Generator | Sequence[np.random.Generator],
) -> np.ndarray:
    """One action per row of logits, among the allowed actions only (for trained policies).

    Args:
        logits: ``[B, K]`` unnormalised log-probabilities.
        masks: ``[B, K]`` bool, the allowed actions (at least one per row).
        deterministic: take the largest allowed logit (the first on a tie) instead of a draw.
        rng: draws from the masked softmax when not ``deterministic``: one generator for every
            row (one draw per row, in order), or one generator per row ``[B]`` (several
            instances deciding together; a generator repeated ``r`` times draws as one
            generator over ``r`` rows would).

    Returns:
        ``[B]`` int actions in ``0..K-1``.

    Example:
        >>> import numpy as np
        >>> logits = np.array([[0.0, 2.0, 1.0], [5.0, 0.0, 0.0]])
        >>> masks = np.array([[True, False, True], [False, True, True]])
        >>> masked_choice(logits, masks, True, np.random.default_rng(0)).tolist()
        [2, 1]
        >>> drawn = masked_choice(logits, masks, False, np.random.default_rng(0))
        >>> bool(masks[[0, 1], drawn].all())
        True
    """
    masked = np.where(masks, logits.astype(np.float64), -np.inf)
    if deterministic:
        return masked.argmax(axis=1)
    z = np.exp(masked - masked.max(axis=1, keepdims=True))
    cumulative = np.cumsum(z / z.sum(axis=1, keepdims=True), axis=1)
    if isinstance(rng, np.random.Generator):
        draws = rng.random((masked.shape[0], 1))
    else:
        draws = np.array([[generator.random()] for generator in rng])
    return np.minimum((cumulative < draws).sum(axis=1), masked.shape[1] - 1)


def distinct_choice(
    logits: np.ndarray,
    masks: np.ndarray,
    deterministic: bool,
    rng: np.random.Generator | Sequence[np.random.Generator],
) -> np.ndarray:
    """Joint actions in which no two sensors take one target: the sensors choose in turn
    (sensor 0 first), each by :func:`masked_choice` among its allowed actions but the targets
    the sensors before it took (the null action when nothing else is left). What a policy
    trained with the conflict-free head (``--net autoregressive``,
    :class:`~ssa_marl.training.autoregressive.ConflictFreeDistribution`) does.

    Args:
        logits: ``[B, M, K]`` each sensor's unnormalised log-probabilities (``0`` the null
            action).
        masks: ``[B, M, K]`` bool, the allowed actions.
        deterministic: each sensor takes its largest remaining logit (the first on a tie).
        rng: one generator for every row, or one per joint action ``[B]`` (it draws for
            sensor 0, 1, ... in turn).

    Returns:
        ``[B, M]`` int actions.

    Example:
        >>> import numpy as np
        >>> logits = np.array([[[0.0, 3.0, 1.0], [0.0, 2.0, 1.5]]])  # both prefer target 0
        >>> masks = np.ones((1, 2, 3), bool)
        >>> distinct_choice(logits, masks, True, np.random.default_rng(0)).tolist()
        [[1, 2]]
    """
    logits, masks = np.asarray(logits), np.asarray(masks, dtype=bool)
    count, sensors, size = logits.shape
    taken = np.zeros((count, size), dtype=bool)  # the targets taken so far
    actions = np.zeros((count, sensors), dtype=np.int64)
    rows = np.arange(count)
    for m in range(sensors):  # a handful of sensors; each choice is batched over B
        free = masks[:, m] & ~taken
        free[:, 0] |= ~free[:, 1:].any(axis=1)
        actions[:, m] = masked_choice(logits[:, m], free, deterministic, rng)
        taken[rows, actions[:, m]] = True
        taken[:, 0] = False
    return actions
