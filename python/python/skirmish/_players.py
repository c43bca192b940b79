"""The scripted baselines and ``eval``'s score rows, from Python."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from . import _native
from ._env import _INDEX_OF_ID, flat_action, load_scenario


class ScriptedPlayer:
    """A scripted baseline: ``"NA"`` (always no_op), ``"R"`` (a random available function,
    uniform points), ``"RA"`` (select_army, then attack_screen at a random pixel) or
    ``"AWN"`` (select_army, then attack the enemy pixel with the fewest hit points).

    Calling it on an observation (a :class:`~skirmish.SkirmishEnv` observation dict) gives
    an action in the env's dict form. It reads only the feature layers and the available
    actions, as the Rust players do; ``seed`` seeds R and RA.
    """

    def __init__(self, name: str, seed: int = 0):
        self._native = _native.ScriptedPlayer(str(name), int(seed))
        self.name = self._native.name

    def __call__(self, obs: dict[str, np.ndarray]) -> dict[str, Any]:
        screen = np.ascontiguousarray(obs["feature_screen"], dtype=np.uint8)
        available = [int(a) for a in np.asarray(obs["available_actions"]).reshape(-1)]
        function_id, screen_point, screen2_point = self._native.act(screen, available)
        action: dict[str, Any] = {"function": _INDEX_OF_ID[function_id]}
        action["screen"] = np.array(screen_point or (0, 0), dtype=np.int64)
        action["screen2"] = np.array(screen2_point or (0, 0), dtype=np.int64)
        return action

    def __repr__(self) -> str:
        return f"ScriptedPlayer({self.name!r})"


def evaluate(
    player: str | Callable[[dict[str, np.ndarray]], Any],
    scenario: str = "8m",
    episodes: int = 1000,
    seed: int = 0,
    threads: int = 1,
    unit_types: str | None = None,
    name: str | None = None,
    screen_size: int | None = None,
) -> dict[str, Any]:
    """Plays ``episodes`` episodes and returns ``eval``'s score row: a dict of
    ``scenario``, ``player``, ``episodes``, ``wins``, ``draws``, ``losses``, ``score``
    (``(wins + draws / 2) / episodes``), ``attack_clicks`` (the player's attack_screen
    clicks) and ``attack_clicks_on_enemy`` (those on a pixel showing an enemy).

    ``player`` is a scripted player's name (``"NA"``, ``"R"``, ``"RA"``, ``"AWN"``; the
    same numbers as ``skirmish eval --player ... --seed ...``, whatever ``threads``) or a
    callable from an observation dict to an action (any form ``SkirmishEnv.step`` takes).
    The episodes are spread over 16 environments as ``eval`` spreads them; a callable is
    called with the GIL held, so ``threads`` > 1 buys it little. An invalid action or an
    exception in the callable stops the evaluation and is raised. ``screen_size`` overrides
    the scenario's (a policy trained at another size).
    """
    spec = load_scenario(scenario, unit_types, screen_size)
    if isinstance(player, str):
        return _native.evaluate(player, spec, int(episodes), int(seed), int(threads))
    if not callable(player):
        raise ValueError("player must be a scripted player's name or a callable")

    def native_player(obs: dict[str, np.ndarray]) -> list[int]:
        function_id, screen, screen2 = flat_action(player(obs))
        index = _INDEX_OF_ID.get(function_id)
        if index is None:
            raise ValueError(f"unknown function id {function_id}")
        return [function_id, *(screen or (0, 0)), *(screen2 or (0, 0))]

    label = name or getattr(player, "name", None) or getattr(player, "__name__", "python")
    return _native.evaluate(native_player, spec, int(episodes), int(seed), int(threads), name=str(label))
