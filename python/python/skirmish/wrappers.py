"""Wrappers for libraries that want one flat action space.

:class:`FlatActions` turns the ``Dict`` action into ``MultiDiscrete([5, S, S, S, S])``
(function index, x, y, x2, y2; the points a function does not take are ignored) and gives
the masks in the form SB3-contrib's ``MaskablePPO`` and CleanRL's invalid-action-masking
examples take: ``action_masks()`` (and ``info["action_mask"]``) is the concatenation of one
boolean mask per component, the function mask first, every pixel allowed.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ._env import FUNCTIONS


class FlatActions(gym.ActionWrapper):
    def __init__(self, env: gym.Env):
        super().__init__(env)
        size = env.unwrapped.screen_size
        self._size = size
        self.action_space = spaces.MultiDiscrete([len(FUNCTIONS), size, size, size, size])
        self._points_mask = np.ones(4 * size, dtype=bool)

    def action(self, action):
        action = np.asarray(action, dtype=np.int64)
        return {"function": int(action[0]), "screen": action[1:3], "screen2": action[3:5]}

    def _flat_mask(self, function_mask: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(function_mask, dtype=bool), self._points_mask])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        info["action_mask"] = self._flat_mask(info["action_mask"])
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        info["action_mask"] = self._flat_mask(info["action_mask"])
        return obs, reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        return self._flat_mask(self.env.unwrapped.action_masks())
