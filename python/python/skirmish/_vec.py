"""VecEnv: N environments stepped in Rust, as a ``gymnasium.vector.VectorEnv``."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native
from ._env import _INVALID, action_space, load_scenario, observation_space


class VecEnv(VectorEnv):
    """``num_envs`` environments of one scenario stepped together in Rust on a pool of
    ``threads`` threads, the GIL released while they step. Env i is seeded
    ``skirmish.env_seed(seed, i)``, so results do not depend on ``threads``.

    Observations come back stacked (``feature_screen`` is ``(N, L, S, S)`` uint8, ...).
    Actions are a dict of arrays (``function`` ``(N,)``, ``screen`` and ``screen2``
    ``(N, 2)``; the batched single-env action space) or an ``(N, 5)`` integer array of
    function index, x, y, x2, y2. An env whose episode ends is reset in the same step
    (``AutoresetMode.SAME_STEP``): its last observation is in ``info["final_obs"]`` and
    its outcome in ``info["outcome"]`` (with the ``_final_obs`` and ``_outcome`` masks).
    ``info["action_mask"]`` is the ``(N, 5)`` function mask. An invalid action (an
    unavailable function, a point off the screen) is replaced by no_op, the reason in
    ``info["invalid_action"][i]`` (mask ``_invalid_action``); with
    ``invalid_action="raise"`` it raises ``ValueError`` naming the env, before any env
    steps.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        scenario: str = "8m",
        num_envs: int = 1,
        seed: int = 0,
        threads: int = 1,
        screen_size: int | None = None,
        step_mul: int | None = None,
        reward: str | None = None,
        unit_types: str | None = None,
        invalid_action: str = "no_op",
        **ignored: Any,
    ):
        # gymnasium.make_vec passes the registration's kwargs; render_mode has no batch form.
        unknown = set(ignored) - {"render_mode", "max_episode_steps"}
        if unknown:
            raise TypeError(f"VecEnv got unexpected arguments {sorted(unknown)}")
        if invalid_action not in _INVALID:
            raise ValueError(f"invalid_action must be one of {_INVALID}, not {invalid_action!r}")
        self.invalid_action = invalid_action
        spec = load_scenario(scenario, unit_types, screen_size, step_mul, reward)
        self._native = _native.VecEnv(spec, int(num_envs), int(seed), int(threads))
        info = spec.info()
        self.scenario = info["name"]
        self.screen_size = info["screen_size"]
        self.num_envs = int(num_envs)
        self.threads = int(threads)
        self.single_observation_space = observation_space(self.screen_size)
        self.single_action_space = action_space(self.screen_size)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options:
            raise ValueError(f"VecEnv.reset takes no options, got {sorted(options)}")
        if isinstance(seed, (list, tuple)):
            raise ValueError("VecEnv.reset takes one seed (env i gets env_seed(seed, i))")
        if seed is not None:
            self._np_random, self._np_random_seed = np.random.default_rng(seed), seed
        obs, info = self._native.reset(seed)
        self._started = True
        return obs, info

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        return self._native.step(self._rows(actions), self.invalid_action == "no_op")

    def _rows(self, actions) -> np.ndarray:
        """The ``(N, 5)`` int64 array of function index, x, y, x2, y2 (Rust checks the
        indices and points)."""
        n = self.num_envs
        if isinstance(actions, dict):
            try:
                function = np.asarray(actions["function"])
                screen = np.asarray(actions.get("screen", np.zeros((n, 2), np.int64)))
                screen2 = np.asarray(actions.get("screen2", np.zeros((n, 2), np.int64)))
            except KeyError:
                raise ValueError("an action dict needs 'function' (an (N,) array of indices)") from None
            if function.shape != (n,) or screen.shape != (n, 2) or screen2.shape != (n, 2):
                raise ValueError(
                    f"actions must be function ({n},), screen ({n}, 2), screen2 ({n}, 2); got "
                    f"{function.shape}, {screen.shape}, {screen2.shape}"
                )
            rows = np.concatenate([function[:, None], screen, screen2], axis=1)
        else:
            rows = np.asarray(actions)
        if rows.shape != (n, 5):
            raise ValueError(
                f"actions must have shape ({n}, 5) (function index, x, y, x2, y2), not {rows.shape}"
            )
        if rows.dtype != np.int64:
            if not np.issubdtype(rows.dtype, np.integer):
                raise ValueError(f"actions must be integers, not {rows.dtype}")
            rows = rows.astype(np.int64)
        return rows

    def close_extras(self, **kwargs):
        self._native = None
