"""Masked recurrent PPO: sb3-contrib's ``RecurrentPPO`` with invalid-action masks.

The dissertation's Ch. 5 network is FC -> LSTM -> mask (Fig. 5.2: fully connected layers, then
an LSTM, then the logits with the invalid actions masked); sb3-contrib has recurrent PPO and
masked PPO but not both (its issue #101). :class:`MaskableRecurrentPPO` adds to
``RecurrentPPO``:

* masks read from the env each step (``env_method("action_masks")``, as ``MaskablePPO``) and
  applied to the logits when sampling;
* the masks stored in the rollout buffer (:class:`MaskableRecurrentRolloutBuffer`, padded with
  the sequences like every other field) and applied again in the loss, so the ratio and the
  entropy are those of the masked distribution;
* LSTM states reset at episode starts, as in ``RecurrentPPO``.

Its interface follows sb3-contrib: the policy ``"MlpLstmPolicy"``
(:class:`MaskableRecurrentActorCriticPolicy`, with ``lstm_hidden_size`` and the other keywords of
``RecurrentActorCriticPolicy``), ``learn(..., use_masking=True)`` and
``predict(observation, state=None, episode_start=None, deterministic=False, action_masks=None)``,
which returns ``(actions, state)`` as both ``RecurrentPPO`` and ``MaskablePPO`` do.

The buffer is in :mod:`ssa_marl.training.recurrent_buffer`, the policy and :class:`FCFeatures`
in :mod:`ssa_marl.training.recurrent_policy` (both re-exported here).

>>> import numpy as np
>>> from ssa_marl.training import make_vec_env
>>> vec = make_vec_env("action_masking_study_corrected", scheme="centralised", num_envs=2,
...                    overrides={"targets.count": 4, "horizon_steps": 5})
>>> model = MaskableRecurrentPPO("MlpLstmPolicy", vec, n_steps=8, batch_size=8, n_epochs=1,
...                              seed=0, policy_kwargs={"lstm_hidden_size": 8})
>>> model.learn(16).num_timesteps
16
"""

from __future__ import annotations

from copy import deepcopy
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import RecurrentPPO
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv

from ssa_marl._compat import moved_names
from ssa_marl.training.recurrent_buffer import MaskableRecurrentRolloutBuffer
from ssa_marl.training.recurrent_policy import MaskableRecurrentActorCriticPolicy, _pair

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


class MaskableRecurrentPPO(RecurrentPPO):
    """Recurrent PPO with invalid-action masks: sb3-contrib's ``RecurrentPPO`` whose rollouts
    sample from the masked policy (the masks read from the env each step), whose rollout
    buffer keeps the masks, and whose loss applies them again; LSTM states reset at episode
    starts.

    Built with ``RecurrentPPO``'s arguments: the policy (``"MlpLstmPolicy"``, i.e.
    :class:`MaskableRecurrentActorCriticPolicy`, or that class), the env (a VecEnv answering
    ``env_method("action_masks")``) and its keywords (``learning_rate``, ``n_steps``,
    ``batch_size``, ``n_epochs``, ``gamma``, ``gae_lambda``, ``clip_range``, ``ent_coef``,
    ``vf_coef``, ``max_grad_norm``, ``target_kl``, ``policy_kwargs``, ``seed``, ``device``, ...).

    Raises:
        ValueError: the policy is not a :class:`MaskableRecurrentActorCriticPolicy`.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.training import make_vec_env
        >>> vec = make_vec_env("action_masking_study_corrected", scheme="centralised", num_envs=2,
        ...                    overrides={"targets.count": 4, "horizon_steps": 5})
        >>> model = MaskableRecurrentPPO("MlpLstmPolicy", vec, n_steps=8, batch_size=8,
        ...                              policy_kwargs={"lstm_hidden_size": 8})
        >>> observations = vec.reset()
        >>> masks = np.stack(vec.env_method("action_masks"))  # [2 copies, 3 sensors x 5]
        >>> actions, state = model.predict(observations, episode_start=np.ones(2, bool),
        ...                                action_masks=masks)
        >>> allowed = np.take_along_axis(masks.reshape(2, 3, 5), actions[..., None], axis=2)
        >>> actions.shape, bool(allowed.all())
        ((2, 3), True)
    """

    policy_aliases: ClassVar[dict[str, type]] = {
        "MlpLstmPolicy": MaskableRecurrentActorCriticPolicy
    }
    policy: MaskableRecurrentActorCriticPolicy  # checked by _setup_model
    rollout_buffer: MaskableRecurrentRolloutBuffer  # built by _setup_model
    _last_lstm_states: RNNStates  # type: ignore[assignment]  # sb3-contrib's: None until set up

    def _setup_model(self) -> None:
        super()._setup_model()
        if not isinstance(self.policy, MaskableRecurrentActorCriticPolicy):
            raise ValueError("MaskableRecurrentPPO needs a MaskableRecurrentActorCriticPolicy")
        self.rollout_buffer = MaskableRecurrentRolloutBuffer(
            self.n_steps,
            self.observation_space,
            self.action_space,
            self.rollout_buffer.hidden_state_shape,
            self.device,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            n_envs=self.n_envs,
        )
        self.use_masking = True

    def learn(self, total_timesteps: int, callback=None, log_interval: int = 1,
              tb_log_name: str = "MaskableRecurrentPPO", reset_num_timesteps: bool = True,
              progress_bar: bool = False, use_masking: bool = True):  # fmt: skip
        """Train for ``total_timesteps`` VecEnv entry steps, as ``RecurrentPPO.learn``.

        Args:
            total_timesteps: entry steps to train (SB3 stops after the rollout that reaches it).
            callback: SB3 callback(s).
            log_interval: updates between log writes.
            tb_log_name: the TensorBoard run name.
            reset_num_timesteps: start the step counter at 0 (``False``: continue it).
            progress_bar: show SB3's progress bar.
            use_masking: sample from and train the masked distribution (the env must answer
                ``env_method("action_masks")``).

        Returns:
            The model itself.
        """
        self.use_masking = use_masking
        return super().learn(
            total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar
        )

    def predict(
        self, observation, state=None, episode_start=None, deterministic=False, action_masks=None
    ):
        """The policy's :meth:`MaskableRecurrentActorCriticPolicy.predict`: ``(actions,
        state)`` for observations, LSTM states, episode starts and flat masks."""
        return self.policy.predict(observation, state, episode_start, deterministic, action_masks)

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """Fill ``rollout_buffer`` with one rollout of ``n_rollout_steps`` per env entry,
        sampling from the masked policy and storing the masks; truncated episodes are
        bootstrapped with the value of their terminal observation.

        Args:
            env: the VecEnv.
            callback: the SB3 callback (its ``on_step`` can stop the rollout).
            rollout_buffer: the model's :class:`MaskableRecurrentRolloutBuffer`.
            n_rollout_steps: steps per env entry.

        Returns:
            ``False`` if the callback stopped training, else ``True``.

        Raises:
            ValueError: masking is on and ``env`` gives no action masks.
            TypeError: ``rollout_buffer`` is not a :class:`MaskableRecurrentRolloutBuffer`.
        """
        use_masking = self.use_masking
        if use_masking and not is_masking_supported(env):
            raise ValueError("the environment gives no action_masks(); use use_masking=False")
        if not isinstance(rollout_buffer, MaskableRecurrentRolloutBuffer):
            raise TypeError("MaskableRecurrentPPO collects into a MaskableRecurrentRolloutBuffer")
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        lstm_states = deepcopy(self._last_lstm_states)
        masks = None
        for _ in range(n_rollout_steps):
            if use_masking:
                masks = get_action_masks(env)
            assert self._last_obs is not None  # set by learn()'s setup, then by every step
            with th.no_grad():
                obs = obs_as_tensor(self._last_obs, self.device)
                starts = th.tensor(self._last_episode_starts, dtype=th.float32, device=self.device)
                actions, values, log_probs, lstm_states = self.policy(
                    obs, lstm_states, starts, action_masks=masks
                )
            actions = actions.cpu().numpy()
            new_obs, rewards, dones, infos = env.step(actions)
            assert isinstance(new_obs, np.ndarray)  # Box observations: the buffer stores no dicts
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)
            for idx, done in enumerate(dones):  # bootstrap truncated episodes (SB3 #633)
                terminal = infos[idx].get("terminal_observation")
                if done and terminal is not None and infos[idx].get("TimeLimit.truncated", False):
                    hidden, cell = lstm_states.vf
                    state = (hidden[:, idx : idx + 1, :].contiguous(),
                             cell[:, idx : idx + 1, :].contiguous())  # fmt: skip
                    terminal_obs, _ = self.policy.obs_to_tensor(terminal)
                    assert isinstance(terminal_obs, th.Tensor)  # a Box observation
                    with th.no_grad():
                        value = self.policy.predict_values(
                            terminal_obs,
                            state,
                            th.zeros(1, dtype=th.float32, device=self.device),
                        )[0]
                    rewards[idx] += self.gamma * value
            rollout_buffer.add(
                self._last_obs,
                actions,
                rewards,
                self._last_episode_starts,
                values,
                log_probs,
                lstm_states=self._last_lstm_states,
                action_masks=masks,
            )
            self._last_obs, self._last_episode_starts = new_obs, dones
            self._last_lstm_states = lstm_states
        with th.no_grad():
            starts = th.tensor(dones, dtype=th.float32, device=self.device)
            values = self.policy.predict_values(
                th.as_tensor(new_obs, device=self.device), _pair(lstm_states.vf), starts
            )
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
        callback.on_rollout_end()
        return True

    def train(self) -> None:
        """One update: PPO's clipped objective over the rollout's padded sequences (padding
        left out of every mean), with the stored masks applied; ``n_epochs`` passes in
        minibatches of ``batch_size`` (stopped early when the KL passes ``1.5 * target_kl``),
        then the losses logged under ``train/``."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        schedule = self.clip_range
        assert callable(schedule)  # made a schedule by _setup_model
        clip_range = schedule(self._current_progress_remaining)
        log: dict[str, list[float]] = {k: [] for k in ("pg", "value", "entropy", "clip", "kl")}
        for _ in range(self.n_epochs):
            stop = False
            for data in self.rollout_buffer.get(self.batch_size):
                actions = data.actions
                if isinstance(self.action_space, spaces.Discrete):
                    actions = actions.long().flatten()
                real = data.mask > 1e-8  # not padding
                values, log_prob, entropy = self.policy.evaluate_actions(
                    data.observations,
                    actions,
                    data.lstm_states,
                    data.episode_starts,
                    action_masks=data.action_masks if self.use_masking else None,
                )
                advantages = data.advantages
                if self.normalize_advantage:
                    advantages = (advantages - advantages[real].mean()) / (
                        advantages[real].std() + 1e-8
                    )
                ratio = th.exp(log_prob - data.old_log_prob)
                surrogate = th.min(
                    advantages * ratio, advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
                )
                policy_loss = -surrogate[real].mean()
                value_loss = ((data.returns - values.flatten()) ** 2)[real].mean()
                entropy_loss = -entropy[real].mean()
                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
                with th.no_grad():
                    log_ratio = log_prob - data.old_log_prob
                    kl = ((th.exp(log_ratio) - 1) - log_ratio)[real].mean().item()
                for key, value in (
                    ("pg", policy_loss.item()),
                    ("value", value_loss.item()),
                    ("entropy", entropy_loss.item()),
                    ("clip", ((ratio - 1).abs() > clip_range).float()[real].mean().item()),
                    ("kl", kl),
                ):
                    log[key].append(value)
                if self.target_kl is not None and kl > 1.5 * self.target_kl:
                    stop = True
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            self._n_updates += 1
            if stop:
                break
        buffer = self.rollout_buffer
        names = {"entropy": "entropy_loss", "pg": "policy_gradient_loss", "value": "value_loss",
                 "kl": "approx_kl", "clip": "clip_fraction"}  # fmt: skip
        for key, name in names.items():
            self.logger.record(f"train/{name}", float(np.mean(log[key])) if log[key] else 0.0)
        self.logger.record(
            "train/explained_variance",
            explained_variance(buffer.values.flatten(), buffer.returns.flatten()),
        )
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
