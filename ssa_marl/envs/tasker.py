"""The centralised tasker: the dissertation's single-agent view of the same world.

``CentralisedTasker(parallel_env)`` is a ``gymnasium.Env`` that drives every sensor of an
:class:`~ssa_marl.envs.parallel.SSAParallelEnv` with one ``MultiDiscrete([N + 1] * M)`` action
(Eq. 3.2, the joint action of the whole network): ``a[m]`` is sensor ``m``'s action. Its
observation is the parallel env's global state (one flat ``Box``; with
``dict_observation=True`` a ``Dict`` with the flat mask as well), its reward the network
(team) reward, and :meth:`~CentralisedTasker.action_masks` gives the flat ``[M * (N + 1)]``
boolean mask in the layout sb3-contrib's ``MaskablePPO`` expects (sensor 0's ``N + 1`` entries
first). Its info (numbers and arrays only, the same keys after a reset and a step:
:data:`~ssa_marl.envs.infos.TASKER_INFO_KEYS`) holds ``action_mask`` (flat),
``agent_observations`` (the ``[M, D]`` per-agent vectors, so that a policy trained per sensor
can drive the joint action), the parallel env's shared values (``step``, ``time_s``, the
catalogue statistics, ``team_reward``, ``TimeLimit.truncated``) and its per-sensor fields as
``[M]`` arrays (``action``, ``invalid_action``, ``failed_observation``,
``duplicate_tasking``, ``slewing``); ``view`` too with ``catalogue_view=True``.

``centralised_tasker(scenario, overrides=None, ...)`` builds one from a scenario; it is also
``gymnasium.make("ssa_marl/CentralisedTasker-v1", scenario=..., overrides={...})``.

Because it steps the very same world, driving it with ``a`` and the parallel env with
``{sensor_m: a[m]}`` from the same seed gives identical trajectories (tested).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np

from ssa_marl.envs.arguments import DEFAULT_SCENARIO, merged_overrides
from ssa_marl.envs.infos import tasker_info
from ssa_marl.envs.parallel import SSAParallelEnv
from ssa_marl.scenario import Scenario


class CentralisedTasker(gymnasium.Env):
    """One agent choosing every sensor's action: a ``gymnasium.Env`` over a parallel env.

    Its action is ``MultiDiscrete([N + 1] * M)``, ``a[m]`` sensor ``m``'s action (0 the null
    action, ``n + 1`` target ``n``); its observation the parallel env's global state
    (``Box(float32, (S,))``, or with ``dict_observation`` a ``Dict`` of it and the flat mask);
    its reward the network (team) reward. :meth:`action_masks` gives the flat
    ``[M * (N + 1)]`` mask that sb3-contrib's ``MaskablePPO`` expects. Driving it with ``a``
    and the parallel env with ``{sensor_m: a[m]}`` from the same seed gives the same
    trajectory.

    Args:
        parallel_env: the :class:`~ssa_marl.envs.parallel.SSAParallelEnv` it drives (and
            owns: closing the tasker closes it).
        dict_observation: observe ``Dict(observation: [S], action_mask: [M * (N + 1)] int8)``
            instead of the flat state.

    Raises:
        TypeError: ``parallel_env`` is not an ``SSAParallelEnv``.

    Example:
        >>> from ssa_marl.envs.parallel import SSAParallelEnv
        >>> tasker = CentralisedTasker(SSAParallelEnv(overrides={"targets.count": 5}))
        >>> observation, info = tasker.reset(seed=0)
        >>> tasker.action_space, observation.shape, tasker.action_masks().shape
        (MultiDiscrete([6 6 6]), (45,), (18,))
        >>> observation, reward, terminated, truncated, info = tasker.step([0, 0, 0])
        >>> type(reward).__name__, terminated, truncated, info["step"], info["action"].tolist()
        ('float', False, False, 1, [0, 0, 0])
    """

    # gymnasium annotates Env.metadata as an instance attribute; it is a class attribute.
    metadata: ClassVar[dict[str, Any]] = {  # type: ignore[misc]
        "render_modes": ["human", "rgb_array"],
        "render_fps": 4,
    }

    def __init__(self, parallel_env: SSAParallelEnv, *, dict_observation: bool = False) -> None:
        if not isinstance(parallel_env, SSAParallelEnv):
            raise TypeError(
                f"CentralisedTasker wraps an SSAParallelEnv, got {type(parallel_env).__name__}"
            )
        self.parallel_env = parallel_env
        self.render_mode = parallel_env.render_mode
        self.dict_observation = dict_observation
        n, m = parallel_env.num_targets, parallel_env.num_sensors
        self.action_space = gymnasium.spaces.MultiDiscrete([n + 1] * m)
        state_space = parallel_env.state_space
        if dict_observation:
            self.observation_space = gymnasium.spaces.Dict(
                {
                    "observation": state_space,
                    "action_mask": gymnasium.spaces.Box(0, 1, (m * (n + 1),), np.int8),
                }
            )
        else:
            self.observation_space = state_space

    @property
    def scenario(self) -> Scenario:
        """The validated :class:`~ssa_marl.scenario.Scenario` of the parallel env."""
        return self.parallel_env.scenario

    def _observation(self):
        state = self.parallel_env.state()
        if self.dict_observation:
            return {"observation": state, "action_mask": self.action_masks().astype(np.int8)}
        return state

    def _info(self, infos: dict[str, dict]) -> dict[str, Any]:
        return tasker_info(self.action_masks(), infos, self.parallel_env.agent_observations())

    def catalogue_view(self):
        """The estimated catalogue now (the parallel env's
        :meth:`~ssa_marl.envs.parallel.SSAParallelEnv.catalogue_view`).

        Returns:
            A :class:`~ssa_marl.envs.view.CatalogueView`.
        """
        return self.parallel_env.catalogue_view()

    def action_masks(self) -> np.ndarray:
        """The allowed actions now, flat (the layout of sb3-contrib's ``MaskablePPO``).

        Returns:
            ``[M * (N + 1)]`` bool: sensor 0's ``N + 1`` actions, then sensor 1's, ...

        Raises:
            RuntimeError: before ``reset()``.
        """
        if self.parallel_env.mask is None:
            raise RuntimeError("call reset() before action_masks()")
        return self.parallel_env.mask.T.ravel().copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a new episode of the parallel env (Gymnasium's reset).

        Args:
            seed: reseeds the episode's generator; ``None`` continues the parallel env's (on
                the very first reset, one drawn from the tasker's own generator).
            options: passed to the parallel env's reset (ignored there).

        Returns:
            ``(observation, info)``: the global state ``[S]`` float32 (or the ``Dict`` with
            ``dict_observation``) and the tasker's info
            (:data:`~ssa_marl.envs.infos.TASKER_INFO_KEYS`).
        """
        super().reset(seed=seed)
        if seed is None and self.parallel_env.np_random is None:
            seed = int(self.np_random.integers(2**31))
        _, infos = self.parallel_env.reset(seed=seed, options=options)
        return self._observation(), self._info(infos)

    def step(self, action):
        """Advance the world by one step with every sensor's action (Gymnasium's step).

        Args:
            action: ``[M]`` the joint action, ``action[m]`` sensor ``m``'s (0 the null
                action, ``n + 1`` target ``n``).

        Returns:
            ``(observation, reward, terminated, truncated, info)``: the next observation, the
            network reward (float), whether every target was lost (with
            ``terminate_when_all_lost``), whether the horizon was reached, and the info.

        Raises:
            ActionError: not one integer in ``0..N`` per sensor, or (with
                ``on_invalid_action: raise``) a masked action.
            RuntimeError: before ``reset()``, or after the episode has ended.
        """
        _, _, terminations, truncations, infos = self.parallel_env.step_joint(action)
        terminated = any(terminations.values())
        truncated = any(truncations.values())
        reward = float(self.parallel_env.last_team_reward)
        return self._observation(), reward, terminated, truncated, self._info(infos)

    def render(self):
        """Draw the world now (the parallel env's :meth:`~SSAParallelEnv.render`).

        Returns:
            An ``[H, W, 3]`` uint8 image with ``render_mode="rgb_array"``, else ``None``.
        """
        return self.parallel_env.render()

    def close(self) -> None:
        """Close the parallel env (its renderer's figure, if any)."""
        self.parallel_env.close()


def centralised_tasker(
    scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
    overrides: Mapping[str, Any] | None = None,
    render_mode: str | None = None,
    *,
    dict_observation: bool = False,
    catalogue_view: bool = False,
    **more_overrides: Any,
) -> CentralisedTasker:
    """A :class:`CentralisedTasker` over a new parallel env of ``scenario``: the entry point of
    ``gymnasium.make("ssa_marl/CentralisedTasker-v1", ...)``.

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario` (default: the corrected action masking study).
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 40}``.
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
        dict_observation: observe ``Dict(observation, action_mask)`` instead of the flat state.
        catalogue_view: also put the :class:`~ssa_marl.envs.view.CatalogueView` in every
            info (``"view"``; not a number: off by default,
            :meth:`CentralisedTasker.catalogue_view` gives it).

    Returns:
        A :class:`CentralisedTasker`.

    Raises:
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> import gymnasium
        >>> import ssa_marl
        >>> tasker = gymnasium.make("ssa_marl/CentralisedTasker-v1",
        ...                         overrides={"targets.count": 10})
        >>> tasker.action_space
        MultiDiscrete([11 11 11])
    """
    more = merged_overrides(None, more_overrides, "centralised_tasker") or {}
    penv = SSAParallelEnv(
        scenario, render_mode, {**(overrides or {}), **more}, catalogue_view=catalogue_view
    )
    return CentralisedTasker(penv, dict_observation=dict_observation)
