"""A PySC2-style facade, for code written against ``pysc2.env.sc2_env.SC2Env``.

::

    from skirmish import sc2
    env = sc2.SC2Env("8m", seed=0)
    timesteps = env.reset()
    while not timesteps[0].last():
        obs = timesteps[0].observation
        if sc2.FUNCTIONS.attack_screen.id in obs["available_actions"]:
            call = sc2.FunctionCall(sc2.FUNCTIONS.attack_screen.id, [[0], [40, 42]])
        else:
            call = sc2.FunctionCall(sc2.FUNCTIONS.select_army.id, [[0]])
        timesteps = env.step([call])

PySC2's function ids (no_op 0, select_rect 3, select_army 7, attack_screen 12,
move_screen 331) and argument lists: ``[[queued], [x, y]]`` for the screen functions,
``[[select_add], [x, y], [x2, y2]]`` for select_rect, ``[[select_add]]`` for select_army
(the flag may be left out; only 0, "now" / "replace", is supported). ``observation`` is a
dict with PySC2's keys: ``feature_screen`` (layers x S x S;
``obs["feature_screen"][sc2.SCREEN_FEATURES.player_relative]`` is one layer),
``available_actions`` (the function ids),
``game_loop``, ``own_units`` and ``enemy_units``. As in PySC2, a step after the last one
starts the next episode, and ``step`` raises ``ValueError`` on an unavailable function.
"""

from __future__ import annotations

import enum
from types import SimpleNamespace
from typing import Any, NamedTuple, Sequence

import numpy as np

from . import _native
from ._env import FUNCTIONS as _FUNCTIONS
from ._env import LAYERS, load_scenario

#: ``FUNCTIONS.attack_screen.id == 12``, and so on (PySC2's ``actions.FUNCTIONS``).
FUNCTIONS = SimpleNamespace(**{f.name: f for f in _FUNCTIONS})
#: ``SCREEN_FEATURES.player_relative == 0``: each layer's index in ``feature_screen``.
SCREEN_FEATURES = SimpleNamespace(**{name: i for i, name in enumerate(LAYERS)})
_BY_ID = {f.id: f for f in _FUNCTIONS}


class StepType(enum.IntEnum):
    FIRST = 0
    MID = 1
    LAST = 2


class TimeStep(NamedTuple):
    """PySC2's ``environment.TimeStep``."""

    step_type: StepType
    reward: float
    discount: float
    observation: dict[str, Any]

    def first(self) -> bool:
        return self.step_type is StepType.FIRST

    def mid(self) -> bool:
        return self.step_type is StepType.MID

    def last(self) -> bool:
        return self.step_type is StepType.LAST


class FunctionCall(NamedTuple):
    """PySC2's ``actions.FunctionCall``: a function id and its argument lists."""

    function: int
    arguments: Sequence[Sequence[int]]


def _points(call: FunctionCall) -> tuple[int, tuple | None, tuple | None]:
    function_id = int(call.function)
    function = _BY_ID.get(function_id)
    if function is None:
        # The Rust side names the known ids.
        return function_id, None, None
    arguments = [list(a) for a in call.arguments]
    # PySC2 puts the queued / select_add flag first; only "now" / "replace" is supported.
    if function.id != 0 and len(arguments) == function.points + 1 and len(arguments[0]) == 1:
        if int(arguments[0][0]) != 0:
            raise ValueError(
                f"{function.name}: queued / select_add {arguments[0][0]} is not supported (only 0)"
            )
        arguments = arguments[1:]
    if len(arguments) != function.points or any(len(a) != 2 for a in arguments):
        raise ValueError(
            f"function {function.name} ({function.id}) takes {function.points} screen point(s) "
            f"[x, y] (after an optional [0] flag), not {call.arguments!r}"
        )
    points = [(int(a[0]), int(a[1])) for a in arguments] + [None, None]
    return function_id, points[0], points[1]


class SC2Env:
    """One environment stepped as PySC2's ``SC2Env`` is (a single agent): ``reset()`` and
    ``step([FunctionCall])`` return a list of one :class:`TimeStep`."""

    def __init__(self, scenario: str = "8m", seed: int = 0, screen_size: int | None = None,
                 step_mul: int | None = None, reward: str | None = None,
                 unit_types: str | None = None):
        self._scenario = load_scenario(scenario, unit_types, screen_size, step_mul, reward)
        self._native = _native.Env(self._scenario, int(seed))
        self._last = True

    def observation_spec(self) -> list[dict[str, tuple]]:
        size = self._scenario.info()["screen_size"]
        return [{"feature_screen": (len(LAYERS), size, size), "available_actions": (0,),
                 "game_loop": (1,), "own_units": (1,), "enemy_units": (1,)}]

    def action_spec(self) -> list[dict[str, Any]]:
        return [{"functions": list(_FUNCTIONS)}]

    def reset(self) -> list[TimeStep]:
        self._last = False
        return [TimeStep(StepType.FIRST, 0.0, 1.0, _observation(self._native.reset()))]

    def step(self, actions: Sequence[FunctionCall]) -> list[TimeStep]:
        if len(actions) != 1:
            raise ValueError(f"one FunctionCall per step (one agent), not {len(actions)}")
        if self._last:
            return self.reset()
        call = actions[0]
        if not isinstance(call, FunctionCall):
            call = FunctionCall(*call)
        native, reward, last, _truncated, _outcome = self._native.step(*_points(call))
        self._last = last
        step_type = StepType.LAST if last else StepType.MID
        return [TimeStep(step_type, float(reward), 0.0 if last else 1.0, _observation(native))]

    def close(self) -> None:
        self._native = None


def _observation(native: tuple) -> dict[str, Any]:
    screen, available, game_loop, own, enemy = native
    ids = np.array([f.id for f, a in zip(_FUNCTIONS, available) if a], dtype=np.int32)
    return {"feature_screen": screen, "available_actions": ids, "game_loop": game_loop,
            "own_units": own, "enemy_units": enemy}
