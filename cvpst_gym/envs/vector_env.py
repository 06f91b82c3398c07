"""The native vector environment: N cars stepped by one compiled call (:mod:`cvpst_gym.envs.state`).

Same step, same physics as :class:`~cvpst_gym.envs.accel_env.CVPSTAccelEnv`; only the batch size
differs. Each sub-environment has its own random generator, seeded ``seed + i`` by
``reset(seed=seed)`` exactly as :class:`gymnasium.vector.SyncVectorEnv` seeds its copies, so a
seeded vector env reproduces N seeded scalar envs. Autoreset follows
:attr:`gymnasium.vector.AutoresetMode.NEXT_STEP`: the step after a sub-environment terminates or
truncates resets it (its action is ignored, its reward is 0, its info is the reset info).
``reset(options={"reset_mask": mask})`` resets only the masked sub-environments.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs import params as params_mod
from cvpst_gym.envs import state as state_mod


class CVPSTVectorEnv(VectorEnv):
    """N CVPST cars stepped together; see :class:`~cvpst_gym.envs.accel_env.CVPSTAccelEnv`.

    ``render()`` returns a tuple with the dashboards of the first ``min(num_envs, 4)`` cars.
    ``info`` holds one ``(num_envs,)`` array per key of :data:`cvpst_gym.envs.observation.INFO_KEYS`,
    each with its ``"_key"`` mask (all True) as Gymnasium's vector envs do.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        """Build ``num_envs`` cars from the keyword arguments of :func:`cvpst_gym.envs.params.make_params`.

        Args:
            num_envs: Number of cars.
            max_episode_steps: Step limit per episode (what ``TimeLimit`` does for the scalar env);
                None = only the task's time limit.
            render_mode: None or ``"rgb_array"``.
            **kwargs: Environment keywords (task, powertrain, reward, ...).
        """
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got num_envs={num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.params = params_mod.make_params(**kwargs)
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        lo, hi = params_mod.observation_bounds(self.params)
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        # The batched spaces directly: what gymnasium's batch_space builds for a Box, without its
        # deep copy of the single space's generator (0.14 ms a space, docs/benchmarks.md)
        batch = (num_envs, 1)
        self.observation_space = spaces.Box(np.tile(lo, batch), np.tile(hi, batch), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (num_envs, 2), dtype=np.float32)
        self._rngs: list[np.random.Generator] | None = None
        self._state: state_mod.EnvState | None = None
        self._info: np.ndarray | None = None
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._mask = np.ones(num_envs, dtype=bool)
        self._masks = {f"_{k}": self._mask for k in self.params.kernel.info_keys}
        self._last_obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._dashboards: list[Any] = []

    def _seed(self, seed: int | list[int | None] | None) -> None:
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int or a list of {n} seeds, got {len(seeds)} seeds")
        if self._rngs is None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        else:
            for i, s in enumerate(seeds):
                if s is not None:
                    self._rngs[i] = seeding.np_random(s)[0]

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all cars (or those in ``options["reset_mask"]``); ``seed`` int → ``seed + i``."""
        self._seed(seed)
        assert self._rngs is not None
        options = dict(options) if options else {}
        mask = options.pop("reset_mask", None)
        if mask is None or self._state is None:
            self._state, obs, info = state_mod.reset_batch(self.params, self._rngs, options)
            self._info = info
            self._last_obs = obs
            self._steps[:] = 0
            self._autoreset[:] = False
            return obs, self._vector_info(info)
        mask = np.asarray(mask)
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},)")
        idx = np.flatnonzero(mask)
        sub, sub_obs, sub_info = state_mod.reset_batch(self.params, [self._rngs[i] for i in idx], options)
        self._state.put(idx, sub)
        self._steps[idx] = 0
        self._autoreset[idx] = False
        obs = self._last_obs.copy()
        obs[idx] = sub_obs
        assert self._info is not None
        info = self._info.copy()
        info[:, idx] = sub_info
        self._info = info
        self._last_obs = obs
        return obs, self._vector_info(info)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every car; cars that ended on the previous step are reset instead (NEXT_STEP)."""
        if self._state is None or self._rngs is None:
            raise RuntimeError("call reset() before step()")
        state, obs, reward, term, trunc, info = state_mod.step_batch(self.params, self._state, actions)
        self._steps += 1
        if self.max_episode_steps is not None:
            trunc = trunc | ((self._steps >= self.max_episode_steps) & ~term)
        if self._autoreset.any():
            idx = np.flatnonzero(self._autoreset)
            sub, sub_obs, sub_info = state_mod.reset_batch(self.params, [self._rngs[i] for i in idx])
            state.put(idx, sub)
            obs[idx] = sub_obs
            reward[idx] = 0.0
            term[idx] = False
            trunc[idx] = False
            self._steps[idx] = 0
            info[:, idx] = sub_info
        self._info = info
        self._last_obs = obs
        self._autoreset = term | trunc
        return obs, reward, term, trunc, self._vector_info(info)

    def kernel_state(self) -> state_mod.EnvState:
        """The cars' state arrays, which the compiled step changes in place (after ``reset``).

        For compiled loops that step the cars themselves (a controller's closed-loop rollout,
        :meth:`agents.cycle_baselines.CycleTracker.closed_loop`); they leave this env's own step count
        and autoreset flags behind, so ``reset()`` it before it is stepped again.
        """
        if self._state is None:
            raise RuntimeError("call reset() before kernel_state()")
        return self._state

    def _vector_info(self, rows: np.ndarray) -> dict[str, Any]:
        info: dict[str, Any] = obs_mod.info_views(self.params.kernel.info_keys, rows)
        info.update(self._masks)  # the "_key" masks, built once (52 f-strings a step cost ~7 µs)
        return info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """Dashboards of the first ``min(num_envs, 4)`` cars."""
        if self.render_mode is None:
            return None
        if self._info is None:
            raise RuntimeError("call reset() before render()")
        from cvpst_gym.envs.render import Dashboard

        k = min(self.num_envs, 4)
        while len(self._dashboards) < k:
            self._dashboards.append(Dashboard(self.params))
        info_of = obs_mod.InfoScalars(self.params.kernel.info_keys)
        frames = [self._dashboards[i].draw(info_of(self._info, i)) for i in range(k)]
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        """Release the dashboard figures."""
        for d in self._dashboards:
            d.close()
        self._dashboards = []

    def __getstate__(self) -> dict[str, Any]:
        """Pickle everything but the dashboard figures."""
        d = self.__dict__.copy()
        d["_dashboards"] = []
        return d
