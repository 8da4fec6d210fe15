"""What a training run is: its arguments, hyper-parameters and presets.

:class:`TrainConfig` holds every argument of ``ssa-marl train`` (CleanRL style, one dataclass).
Hyper-parameters are Stable-Baselines3's own PPO keyword names, plus

* ``net_arch``: hidden layer sizes of the policy and value networks, e.g. ``[64, 64]`` (with
  the recurrent algorithm: the fully connected layers before the LSTM, as in the dissertation's
  Ch. 5 network of Fig. 5.2, fully connected layers -> LSTM -> masked logits);
* ``lstm_hidden_size``: the LSTM's width (recurrent algorithm only; default 64);
* ``activation``: ``tanh`` | ``relu``;
* ``rollout_steps``: environment steps per policy update, summed over the ``num_envs`` copies
  (the dissertation's "training batch size"); SB3's ``n_steps`` (steps per copy and update)
  is ``ceil(rollout_steps / num_envs)`` unless ``n_steps`` is given.

The values come from :data:`DEFAULT_HYPER`, then the preset, then ``--hyper key=value``.

>>> config = TrainConfig("action_masking_study_corrected", "decentralised", num_envs=4,
...                      preset="dissertation_ch3", hyper={"n_epochs": 10})
>>> config.resolved_hyper["net_arch"], config.resolved_hyper["n_epochs"], config.n_steps()
([450], 10, 1000)
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ssa_marl._compat import moved_names
from ssa_marl.errors import TrainingError
from ssa_marl.training.layouts import CRITICS, appends_state
from ssa_marl.types import check_scheme

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

ALGORITHMS = {
    "ppo": "stable_baselines3:PPO",
    "maskable_ppo": "sb3_contrib:MaskablePPO",
    "maskable_recurrent_ppo": "ssa_marl.training.recurrent:MaskableRecurrentPPO",
}
"""``ssa-marl train --algo`` names and the classes that implement (and load) them."""

NETWORKS = ("mlp", "target_scoring", "autoregressive")
"""Policy networks: ``mlp`` is SB3's ``MlpPolicy`` over the flat observation;
``target_scoring`` scores every target with one shared network
(:class:`~ssa_marl.training.networks.TargetScoringPolicy`; ``net_arch`` sizes its per-target
encoder); ``autoregressive`` (centralised, ``maskable_ppo``) is the same network with the
conflict-free joint action, the sensors choosing in turn among the targets the others left
(:class:`~ssa_marl.training.autoregressive.ConflictFreePolicy`). ``activation`` applies to
all."""
SIZE_FREE_NETWORKS = ("target_scoring", "autoregressive")
"""The networks whose weights score a catalogue of any size."""


def _positive(kind: type[int] | type[float]) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, kind) and not isinstance(v, bool) and v > 0


def _fraction(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1


def _non_negative(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0


def _layers(v: Any) -> bool:
    return isinstance(v, list) and all(_positive(int)(x) for x in v)


HYPER_KEYS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "learning_rate": (_positive(float), "a number > 0"),
    "rollout_steps": (_positive(int), "an integer >= 1"),
    "n_steps": (_positive(int), "an integer >= 1"),
    "batch_size": (_positive(int), "an integer >= 1"),
    "n_epochs": (_positive(int), "an integer >= 1"),
    "gamma": (_fraction, "a number in [0, 1]"),
    "gae_lambda": (_fraction, "a number in [0, 1]"),
    "clip_range": (_positive(float), "a number > 0"),
    "ent_coef": (_non_negative, "a number >= 0"),
    "vf_coef": (_non_negative, "a number >= 0"),
    "max_grad_norm": (_positive(float), "a number > 0"),
    "normalize_advantage": (lambda v: isinstance(v, bool), "true | false"),
    "net_arch": (_layers, "a list of layer sizes, e.g. [64, 64]"),
    "activation": (lambda v: v in ("tanh", "relu"), "tanh | relu"),
    "lstm_hidden_size": (_positive(int), "an integer >= 1 (maskable_recurrent_ppo only)"),
}
"""Accepted ``--hyper`` keys: (check, what is allowed)."""

DEFAULT_HYPER: dict[str, Any] = {
    "learning_rate": 3.0e-4,
    "rollout_steps": 1024,
    "batch_size": 256,
    "n_epochs": 5,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.01,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "normalize_advantage": True,
    "net_arch": [256, 256],
    "activation": "tanh",
}
"""Our defaults (docs/training.md: the recipes that learn)."""
TARGET_SCORING_HYPER: dict[str, Any] = {"net_arch": [64, 64]}
"""Where the target-scoring network's defaults differ (its per-target encoder; the reference
recipes of docs/training.md)."""

_RLLIB_PPO = {
    # Tables 3.5 / 5.10 (RLlib PPO: train batch 4000, SGD minibatch 128, clip 0.3, gamma 0.9)
    # and RLlib's defaults for the rest: 30 SGD iterations, lambda 1, no entropy bonus.
    "clip_range": 0.3,
    "gamma": 0.9,
    "rollout_steps": 4000,
    "batch_size": 128,
    "n_epochs": 30,
    "gae_lambda": 1.0,
    "ent_coef": 0.0,
    "vf_coef": 1.0,
}
PRESETS: dict[str, dict[str, Any]] = {
    # Table 3.4: FC [450], tanh; Table 3.5: learning rate 1e-5.
    "dissertation_ch3": {**_RLLIB_PPO, "net_arch": [450], "activation": "tanh",
                         "learning_rate": 1.0e-5},
    # Tables 5.9-5.10, one point of the grid (lr 1e-5, tanh, FC [250, 100]); with
    # --algo maskable_recurrent_ppo the FC layers feed an LSTM of lstm_hidden_size (64) as in
    # Fig. 5.2.
    "dissertation_ch5": {**_RLLIB_PPO, "net_arch": [250, 100], "activation": "tanh",
                         "learning_rate": 1.0e-5},
}  # fmt: skip
"""``--preset`` names and their hyper-parameters: the dissertation's PPO settings, RLlib's
defaults where it gives none. ``dissertation_ch3``: Ch. 3's network and PPO settings (Tables
3.4-3.5: FC [450] tanh, learning rate 1e-5, batch 4000, minibatch 128, clip 0.3, gamma 0.9);
``dissertation_ch5``: one point of Ch. 5's hyper-parameter grid (Tables 5.9-5.10: learning rate
1e-5, tanh, FC [250, 100], the rest as Ch. 3)."""
PRESET_TIMESTEPS = {"dissertation_ch3": 200 * 4000, "dissertation_ch5": 20 * 4000}
"""The dissertation's budgets (training iterations x batch), in environment steps."""


def check_hyper(values: Mapping[str, Any], source: str = "--hyper") -> dict[str, Any]:
    """Check hyper-parameters against :data:`HYPER_KEYS` (names and allowed values).

    Args:
        values: hyper-parameter names and values, e.g. ``{"learning_rate": 1e-4}``.
        source: how the error message names where the values came from (``"--hyper"``).

    Returns:
        A validated copy of ``values``; integers given for float keys (``learning_rate``,
        ``clip_range``, ``max_grad_norm``, ``ent_coef``, ``vf_coef``) become floats.

    Raises:
        TrainingError: an unknown key (with the closest known name, if any) or a value that is
            not allowed; the message names the key and what is allowed.

    Example:
        >>> check_hyper({"learning_rate": 1, "net_arch": [64]})
        {'learning_rate': 1.0, 'net_arch': [64]}
        >>> check_hyper({"gamma": 2})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.TrainingError: --hyper: gamma: got 2; allowed: a number in [0, 1]
        >>> check_hyper({"learnign_rate": 1e-4})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.TrainingError: ... 'learnign_rate' (did you mean 'learning_rate'?); ...
    """
    out = {}
    for key, value in values.items():
        if key not in HYPER_KEYS:
            hint = difflib.get_close_matches(key, HYPER_KEYS, n=1)
            did_you_mean = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise TrainingError(
                f"{source}: unknown hyper-parameter {key!r}{did_you_mean}; allowed: "
                + ", ".join(HYPER_KEYS)
            )
        check, allowed = HYPER_KEYS[key]
        if isinstance(value, int) and not isinstance(value, bool) and key in _FLOAT_KEYS:
            value = float(value)
        if not check(value):
            raise TrainingError(f"{source}: {key}: got {value!r}; allowed: {allowed}")
        out[key] = value
    return out


_FLOAT_KEYS = ("learning_rate", "clip_range", "max_grad_norm", "ent_coef", "vf_coef")


RECURRENT = ("maskable_recurrent_ppo",)
"""Algorithms with an LSTM (``lstm_hidden_size``, default 64: the larger LSTM width of the
dissertation's Ch. 5 hyper-parameter grid, Table 5.9)."""


def resolve_hyper(
    preset: str | None, hyper: Mapping[str, Any], algo: str = "maskable_ppo", net: str = "mlp"
) -> dict[str, Any]:
    """The hyper-parameters of a run: :data:`DEFAULT_HYPER`, then :data:`TARGET_SCORING_HYPER`
    for the target-scoring network, ``lstm_hidden_size`` 64 for a recurrent algorithm, then the
    preset's values, then ``hyper``'s (checked by :func:`check_hyper`).

    Args:
        preset: a name of :data:`PRESETS` (``"dissertation_ch3"``, ``"dissertation_ch5"``) or
            ``None``.
        hyper: the ``--hyper`` values, which override everything else.
        algo: the algorithm (a name of :data:`ALGORITHMS`);
            ``lstm_hidden_size`` applies to the recurrent ones (:data:`RECURRENT`) only.
        net: the policy network (:data:`NETWORKS`).

    Returns:
        Every hyper-parameter of the run, by name.

    Raises:
        TrainingError: an unknown preset, a bad ``hyper`` value, or ``lstm_hidden_size`` for an
            algorithm without an LSTM.

    Example:
        >>> hyper = resolve_hyper("dissertation_ch3", {"n_epochs": 10})
        >>> hyper["net_arch"], hyper["n_epochs"], hyper["gamma"]
        ([450], 10, 0.9)
        >>> resolve_hyper(None, {}, algo="maskable_recurrent_ppo")["lstm_hidden_size"]
        64
        >>> resolve_hyper(None, {}, net="target_scoring")["net_arch"]
        [64, 64]
    """
    if preset is not None and preset not in PRESETS:
        raise TrainingError(f"unknown preset {preset!r}; allowed: {', '.join(PRESETS)}")
    given = check_hyper(hyper)
    if "lstm_hidden_size" in given and algo not in RECURRENT:
        raise TrainingError(
            f"--hyper lstm_hidden_size needs a recurrent algorithm ({', '.join(RECURRENT)}); "
            f"--algo is {algo}"
        )
    recurrent = {"lstm_hidden_size": 64} if algo in RECURRENT else {}
    network = TARGET_SCORING_HYPER if net in SIZE_FREE_NETWORKS else {}
    chosen = PRESETS[preset] if preset is not None else {}
    return {**DEFAULT_HYPER, **network, **recurrent, **chosen, **given}


def default_net(algo: str, preset: str | None) -> str:
    """The policy network of a run that names none.

    Args:
        algo: the algorithm.
        preset: the preset, or ``None``.

    Returns:
        ``"target_scoring"`` (the network that beats random from scratch: docs/training.md),
        or ``"mlp"`` with a dissertation preset or the recurrent algorithm (the dissertation's
        networks, Fig. 5.2).

    Example:
        >>> default_net("maskable_ppo", None), default_net("maskable_ppo", "dissertation_ch3")
        ('target_scoring', 'mlp')
    """
    return "mlp" if preset is not None or algo in RECURRENT else "target_scoring"


@dataclass
class TrainConfig:
    """Every argument of one training run (``ssa-marl train``), checked when it is made.

    Attributes:
        scenario: a bundled scenario name or a YAML path, as given.
        scheme: ``"centralised"`` (one joint action) or ``"decentralised"`` (one policy shared
            by the sensor agents).
        algo: ``"ppo"``, ``"maskable_ppo"`` or ``"maskable_recurrent_ppo"``
            (:data:`ALGORITHMS`).
        timesteps: the budget in environment steps (world transitions), in both schemes.
        seed: the seed of the model and of the copies (copy ``i`` gets ``seed + i``).
        num_envs: copies of the world stepped together.
        overrides: dotted scenario keys and values (``--set``), e.g. ``{"targets.count": 10}``.
        hyper: the ``--hyper`` values, before the defaults and the preset apply.
        preset: a name of :data:`PRESETS` or ``None``.
        agent_id: decentralised: each observation is followed by the one-hot sensor id.
        subprocess: step the copies in worker processes.
        batched: step the copies in one batched world (:mod:`ssa_marl.training.batched`).
        checkpoint_every: environment steps between checkpoints; ``None``: ten per run.
        threads: torch threads.
        net: the policy network, ``"mlp"``, ``"target_scoring"`` or ``"autoregressive"``
            (:data:`NETWORKS`); ``None``
            (the default) chooses :func:`default_net`: the target-scoring network, which
            learns from scratch (docs/training.md), unless a dissertation preset or the
            recurrent algorithm asks for the dissertation's MLP.
        critic: what the value function sees: ``"local"`` (the actor's input), ``"state"``
            (decentralised: the global state as well) or ``"pooled_state"`` (the target-scoring
            network: the state pooled over the sensors); :data:`CRITICS`.
        pretrain: a teacher policy spec to clone before PPO (:mod:`ssa_marl.training.imitation`),
            or ``None``.
        pretrain_steps: environment steps of the teacher's demonstrations.
        pretrain_epochs: passes over the demonstrations.
        resolved_hyper: every hyper-parameter of the run (:func:`resolve_hyper`), set when the
            configuration is made.

    Raises:
        TrainingError: a bad or inconsistent argument (``__post_init__``), e.g.
            ``agent_id`` in the centralised scheme.

    Example:
        >>> config = TrainConfig("action_masking_study_corrected", "decentralised", num_envs=4,
        ...                      hyper={"rollout_steps": 512})
        >>> config.n_steps(), config.every(), config.resolved_hyper["batch_size"]
        (128, 10000, 256)
        >>> TrainConfig("action_masking_study_corrected", "centralised", agent_id=True)
        Traceback (most recent call last):
        ...
        ssa_marl.errors.TrainingError: --agent-id applies to the decentralised scheme only
    """

    scenario: str  # bundled name or YAML path, as given
    scheme: str  # centralised | decentralised
    algo: str = "maskable_ppo"  # ppo | maskable_ppo | maskable_recurrent_ppo
    timesteps: int = 100_000  # environment steps (world transitions), in both schemes
    seed: int = 0
    num_envs: int = 1
    overrides: dict[str, Any] = field(default_factory=dict)  # --set
    hyper: dict[str, Any] = field(default_factory=dict)  # --hyper, before defaults/preset
    preset: str | None = None
    agent_id: bool = False  # decentralised: one-hot sensor id after each observation
    subprocess: bool = False  # step the copies in worker processes
    batched: bool = False  # step the copies in one batched world (ssa_marl.training.batched)
    checkpoint_every: int | None = None  # environment steps; None: 10 checkpoints per run
    threads: int = 1  # torch threads
    net: str | None = None  # the policy network (NETWORKS); None: default_net()
    critic: str = "local"  # what the value function sees: local | state | pooled_state
    pretrain: str | None = None  # a teacher policy spec to clone before PPO (imitation.py)
    pretrain_steps: int = 20_000  # environment steps of the teacher's demonstrations
    pretrain_epochs: int = 10

    def __post_init__(self) -> None:
        if self.net is None:
            self.net = default_net(self.algo, self.preset)
        if self.net not in NETWORKS:
            raise TrainingError(f"--net must be one of {', '.join(NETWORKS)}, got {self.net!r}")
        check_scheme(self.scheme, TrainingError, "--scheme")
        if self.algo not in ALGORITHMS:
            raise TrainingError(f"--algo must be one of {', '.join(ALGORITHMS)}, got {self.algo!r}")
        if self.agent_id and self.scheme != "decentralised":
            raise TrainingError("--agent-id applies to the decentralised scheme only")
        if self.critic not in CRITICS:
            raise TrainingError(
                f"--critic must be one of {', '.join(CRITICS)}, got {self.critic!r}"
            )
        if appends_state(self.critic) and self.scheme != "decentralised":
            raise TrainingError(
                f"--critic {self.critic} applies to the decentralised scheme (the centralised "
                "policy's critic already sees the state)"
            )
        if self.critic == "pooled_state" and self.net != "target_scoring":
            raise TrainingError(
                "--critic pooled_state pools the target-scoring network's per-sensor views of "
                "the state: it needs --net target_scoring (with --net mlp, --critic state's flat "
                "state costs no more)"
            )
        for name in ("timesteps", "num_envs", "threads"):
            if getattr(self, name) < 1:
                raise TrainingError(f"--{name.replace('_', '-')} must be >= 1")
        if self.batched and self.subprocess:
            raise TrainingError("--batched steps every copy in this process: drop --subprocess")
        if self.checkpoint_every is not None and self.checkpoint_every < 1:
            raise TrainingError("--checkpoint-every must be >= 1")
        if self.net == "autoregressive" and (
            self.scheme != "centralised" or self.algo != "maskable_ppo"
        ):
            raise TrainingError(
                "--net autoregressive is the conflict-free joint action of the centralised "
                "scheme: it needs --scheme centralised and --algo maskable_ppo"
            )
        if self.algo in RECURRENT and (self.net != "mlp" or appends_state(self.critic)):
            raise TrainingError(
                f"--algo {self.algo} runs the MLP + LSTM network with a local critic; "
                "--net target_scoring and a state critic need ppo or maskable_ppo"
            )
        if self.pretrain is not None:
            if self.algo != "maskable_ppo":
                raise TrainingError("--pretrain clones a teacher into maskable_ppo policies only")
            from ssa_marl.policies import PolicyError, make_policy

            try:
                make_policy(self.pretrain)
            except PolicyError as exc:
                raise TrainingError(f"--pretrain: {exc}") from None
            if self.pretrain_steps < 1 or self.pretrain_epochs < 1:
                raise TrainingError("--pretrain-steps and --pretrain-epochs must be >= 1")
        self.resolved_hyper = resolve_hyper(self.preset, self.hyper, self.algo, self.net)

    def n_steps(self) -> int:
        """SB3's ``n_steps``: the steps each VecEnv entry takes per policy update.

        Returns:
            The ``n_steps`` hyper-parameter if given, else ``ceil(rollout_steps / num_envs)``.
        """
        h = self.resolved_hyper
        return int(h.get("n_steps") or math.ceil(h["rollout_steps"] / self.num_envs))

    def every(self) -> int:
        """The checkpoint interval.

        Returns:
            Environment steps between checkpoints: ``checkpoint_every``, or a tenth of the
            budget (at least 1).
        """
        return self.checkpoint_every or max(1, self.timesteps // 10)

    def identity(self) -> dict[str, Any]:
        """The settings (besides the resolved scenario) that a resumed run must share with the
        original: not the budget, the checkpoint interval, threads or processes.

        Returns:
            The :data:`TRAIN_IDENTITY_KEYS` values but the scenario, ``hyper`` resolved;
            ``pretrain`` as ``{"teacher", "steps", "epochs"}``, left out when there is no
            teacher (so runs from before ``--pretrain`` stay resumable).
        """
        data = {key: getattr(self, key) for key in TRAIN_IDENTITY_KEYS if key != "scenario"}
        if self.pretrain is None:
            del data["pretrain"]  # runs from before --pretrain existed stay resumable
        else:
            data["pretrain"] = {
                "teacher": self.pretrain,
                "steps": self.pretrain_steps,
                "epochs": self.pretrain_epochs,
            }
        return {**data, "hyper": self.resolved_hyper}


RENAMED_KEYS = {"n_envs": "num_envs"}
"""Keys of ``train.yaml`` and sweep files written before 0.5, and their names now."""


def upgrade_keys(mapping: Mapping[str, Any]) -> dict[str, Any]:
    """Rename the keys of ``train.yaml`` and sweep files written before 0.5 to today's names.

    Args:
        mapping: a ``train.yaml`` record, a sweep's ``train`` section or its swept values.

    Returns:
        A copy of ``mapping`` with the keys of :data:`RENAMED_KEYS` renamed, in the same order.

    Example:
        >>> upgrade_keys({"n_envs": 2, "seed": 0})
        {'num_envs': 2, 'seed': 0}
    """
    return {RENAMED_KEYS.get(key, key): value for key, value in mapping.items()}


TRAIN_IDENTITY_KEYS = ("scenario", "scheme", "algo", "net", "critic", "hyper", "preset", "agent_id",
                 "seed", "num_envs", "pretrain")  # fmt: skip
"""``train.yaml`` keys that define a run (compared on ``--resume``)."""
