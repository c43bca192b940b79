"""SkirmishEnv: one environment as a ``gymnasium.Env`` over the Rust ``Env``."""

from __future__ import annotations

import operator
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native


class Function(NamedTuple):
    """A PySC2 function this environment offers: its id, name and screen points."""

    id: int
    name: str
    points: int


#: The functions, in the order of the available-actions mask and of the ``function``
#: action (an index into this list): no_op 0, select_rect 3, select_army 7,
#: attack_screen 12, move_screen 331 (PySC2's ids).
FUNCTIONS: list[Function] = [Function(id, name, points) for id, name, points, _ in _native.functions()]
#: The feature layers of ``feature_screen``, in order (PySC2's names and values).
LAYERS: list[str] = list(_native.layers())

_ID_OF_INDEX = [f.id for f in FUNCTIONS]
_POINTS = [f.points for f in FUNCTIONS]
_INDEX_OF_ID = {f.id: i for i, f in enumerate(FUNCTIONS)}
_COUNT_HIGH = 2**31 - 1
_INVALID = ("no_op", "raise")


def load_scenario(scenario, unit_types=None, screen_size=None, step_mul=None, reward=None):
    """The native scenario: a shipped name or a file, checked once, with the overrides."""
    return _native.Scenario(str(scenario), unit_types=None if unit_types is None else str(unit_types),
                            screen_size=screen_size, step_mul=step_mul, reward=reward)


def observation_space(size: int) -> spaces.Dict:
    """The observation space of an environment with an ``size`` x ``size`` screen."""
    scalar = spaces.Box(0, _COUNT_HIGH, shape=(1,), dtype=np.int32)
    return spaces.Dict(
        {
            "feature_screen": spaces.Box(0, 255, shape=(len(LAYERS), size, size), dtype=np.uint8),
            "available_actions": spaces.MultiBinary(len(FUNCTIONS)),
            "game_loop": scalar,
            "own_units": scalar,
            "enemy_units": scalar,
        }
    )


def action_space(size: int) -> spaces.Dict:
    """``function`` (an index into :data:`FUNCTIONS`), ``screen`` and ``screen2`` as (x, y)."""
    return spaces.Dict(
        {
            "function": spaces.Discrete(len(FUNCTIONS)),
            "screen": spaces.MultiDiscrete([size, size]),
            "screen2": spaces.MultiDiscrete([size, size]),
        }
    )


def flat_action(action: Any) -> tuple[int, tuple | None, tuple | None]:
    """An action in any of the accepted forms as (PySC2 function id, screen, screen2),
    each point given only when the function takes it.

    Accepted: a dict ``{"function": index, "screen": (x, y), "screen2": (x, y)}`` (the
    action space's form; ``"function_id"`` in place of ``"function"`` takes a PySC2 id),
    or a sequence ``(index, x, y, x2, y2)``.
    """
    if isinstance(action, dict):
        if "function_id" in action:
            function_id = _integer(action["function_id"], "the function id")
            if function_id not in _INDEX_OF_ID:
                # The Rust side names the known ids.
                return function_id, None, None
            index = _INDEX_OF_ID[function_id]
        elif "function" in action:
            index = _index(action["function"])
        else:
            raise ValueError("an action dict needs a 'function' (an index into FUNCTIONS)")
        points = (action.get("screen"), action.get("screen2"))
    else:
        try:
            index, x, y, x2, y2 = action
        except (TypeError, ValueError):
            raise ValueError(
                "an action is a dict (function, screen, screen2) or 5 integers "
                f"(function index, x, y, x2, y2), not {action!r}"
            ) from None
        index = _index(index)
        points = ((x, y), (x2, y2))
    wanted = _POINTS[index]
    if wanted == 0:
        return _ID_OF_INDEX[index], None, None
    if points[0] is None or (wanted == 2 and points[1] is None):
        raise ValueError(f"function {FUNCTIONS[index].name} takes {wanted} screen point(s)")
    screen = _point(points[0])
    return _ID_OF_INDEX[index], screen, _point(points[1]) if wanted == 2 else None


def _integer(value: Any, what: str) -> int:
    """A Python int or numpy integer as an int (a float or a bool is refused)."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{what} must be an integer, not {value!r}")
    try:
        return operator.index(value)
    except TypeError:
        pass
    if isinstance(value, np.ndarray) and value.shape in ((), (1,)):
        return _integer(value.reshape(())[()], what)
    raise ValueError(f"{what} must be an integer, not {value!r}")


def _index(value: Any) -> int:
    index = _integer(value, "the function")
    if not 0 <= index < len(FUNCTIONS):
        raise ValueError(
            f"function index {index} is out of range (0 to {len(FUNCTIONS) - 1}: "
            + ", ".join(f"{i} {f.name}" for i, f in enumerate(FUNCTIONS))
            + ")"
        )
    return index


def _point(value: Any) -> tuple[int, int]:
    try:
        x, y = value
        return _integer(x, "x"), _integer(y, "y")
    except (TypeError, ValueError):
        raise ValueError(f"a screen point is two integers (x, y), not {value!r}") from None


def action_mask(available: np.ndarray) -> np.ndarray:
    """The function mask as booleans (what MaskablePPO and CleanRL's masked examples take)."""
    return available.astype(bool)


def rgb(feature_screen: np.ndarray) -> np.ndarray:
    """A picture of the screen (S x S x 3): own units green, enemies red, selected
    brighter, shaded by hit-point ratio."""
    relative = feature_screen[LAYERS.index("player_relative")]
    selected = feature_screen[LAYERS.index("selected")]
    ratio = feature_screen[LAYERS.index("unit_hit_points_ratio")].astype(np.float32) / 255.0
    image = np.zeros((*relative.shape, 3), dtype=np.uint8)
    shade = (80 + 175 * ratio).astype(np.uint8)
    image[..., 1] = np.where(relative == 1, shade, 0)
    image[..., 0] = np.where(relative == 4, shade, 0)
    image[..., 2] = np.where(selected == 1, 200, 0)
    return image


class SkirmishEnv(gym.Env):
    """One environment: PySC2's feature layers, function + screen-point actions, LTD2 reward.

    Args:
        scenario: a shipped scenario's name (``"8m"``, ``"4-32m"``, ``"16s"``, ...) or a
            path to a scenario file.
        seed: the seed of the first episode (``reset(seed=...)`` reseeds).
        screen_size, step_mul, reward: override the scenario's (``None``: the scenario's
            own; the shipped ones have 84, 8 and ``"ltd2"``). ``reward`` is one of ``ltd2``,
            ``ltd``, ``ltd2_health``, ``win_loss``.
        unit_types: a unit types file in place of the shipped one.
        render_mode: ``None`` or ``"rgb_array"``.
        invalid_action: ``"no_op"`` (the default: an unavailable function, a point off
            the screen or an unknown function id is replaced by no_op and
            ``info["invalid_action"]`` holds the reason, so that every element of
            ``action_space`` steps, as Gymnasium's contract has it) or ``"raise"`` (it
            raises ``ValueError`` and changes nothing).

    ``step`` returns ``(obs, reward, terminated, truncated, info)``: ``terminated`` when a
    side has no units left, ``truncated`` at the scenario's time limit (both sides
    standing). ``info`` holds ``action_mask`` (the available functions as booleans) and,
    on the last step, ``outcome`` (``"win"``, ``"draw"`` or ``"loss"``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 22.4 / 8}

    def __init__(
        self,
        scenario: str = "8m",
        seed: int = 0,
        screen_size: int | None = None,
        step_mul: int | None = None,
        reward: str | None = None,
        unit_types: str | None = None,
        render_mode: str | None = None,
        invalid_action: str = "no_op",
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        if invalid_action not in _INVALID:
            raise ValueError(f"invalid_action must be one of {_INVALID}, not {invalid_action!r}")
        spec = load_scenario(scenario, unit_types, screen_size, step_mul, reward)
        self._native = _native.Env(spec, int(seed))
        info = spec.info()
        self.scenario = info["name"]
        self.screen_size = info["screen_size"]
        self.step_mul = info["step_mul"]
        self.reward_formula = info["reward"]
        self.render_mode = render_mode
        self.invalid_action = invalid_action
        self.observation_space = observation_space(self.screen_size)
        self.action_space = action_space(self.screen_size)
        self.metadata = {**self.metadata, "render_fps": 22.4 / self.step_mul}
        self._obs: dict[str, np.ndarray] | None = None
        self._needs_reset = True

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"SkirmishEnv.reset takes no options, got {sorted(options)}")
        self._obs, info = self._native.reset(seed)
        self._needs_reset = False
        return self._obs, info

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode ends)")
        function_id, screen, screen2 = flat_action(action)
        replace = self.invalid_action == "no_op"
        self._obs, reward, terminated, truncated, info = self._native.step(function_id, screen, screen2, replace)
        self._needs_reset = terminated or truncated
        return self._obs, reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        """The available functions of the current observation (MaskablePPO's hook)."""
        if self._obs is None:
            raise RuntimeError("call reset() first")
        return action_mask(self._obs["available_actions"])

    def render(self):
        if self.render_mode == "rgb_array" and self._obs is not None:
            return rgb(self._obs["feature_screen"])
        return None
