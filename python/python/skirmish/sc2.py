"""PySC2's API over skirmish: code written against ``pysc2.env.sc2_env.SC2Env`` runs on
:class:`SC2Env` with only the environment's construction changed.

::

    from pysc2.agents import scripted_agent
    from pysc2.env import run_loop
    from pysc2.lib import features
    from skirmish import sc2

    env = sc2.SC2Env(map_name="8m", step_mul=8, random_seed=0,
                     agent_interface_format=features.AgentInterfaceFormat(
                         feature_dimensions=features.Dimensions(screen=84, minimap=64)))
    run_loop.run_loop([scripted_agent.DefeatRoaches()], env, max_episodes=10)

:class:`SC2Env` takes PySC2's ``actions.FunctionCall`` objects (``FUNCTIONS.Attack_screen("now",
target)``, ``FUNCTIONS.select_army("select")``, ``FUNCTIONS.no_op()``, or plain
``FunctionCall(12, [[0], [x, y]])``) and returns PySC2-shaped :class:`TimeStep` tuples
whose ``observation`` has attribute and key access (``obs.observation.feature_screen.player_relative``,
``obs.observation["available_actions"]``). Without PySC2 installed, this module carries
the same names: :data:`FUNCTIONS`, :class:`FunctionCall`, :data:`SCREEN_FEATURES`,
:class:`PlayerRelative`, :class:`AgentInterfaceFormat`, :class:`Dimensions`,
:class:`BaseAgent` and :func:`run_loop` (also as ``sc2.actions`` / ``sc2.features``).

What this environment is: PySC2's screen-only interface for one agent against the
built-in opponent, with five functions (no_op, select_rect, select_army, Attack_screen,
Move_screen), the "now" / "select" form of their flags only, and the feature layers it
models (docs/python.md, "From PySC2", lists what is and is not there).
"""

from __future__ import annotations

import enum
import random
import warnings
from types import SimpleNamespace
from typing import Any, NamedTuple, Sequence

import numpy as np

from . import _native
from ._env import LAYERS, load_scenario

# PySC2's `features.SCREEN_FEATURES`: (name, scale), in its order.
_PYSC2_SCREEN = (
    ("height_map", 256), ("visibility_map", 4), ("creep", 2), ("power", 2), ("player_id", 17),
    ("player_relative", 5), ("unit_type", 1962), ("selected", 2), ("unit_hit_points", 1600),
    ("unit_hit_points_ratio", 256), ("unit_energy", 1000), ("unit_energy_ratio", 256),
    ("unit_shields", 1000), ("unit_shields_ratio", 256), ("unit_density", 16),
    ("unit_density_aa", 256), ("effects", 16), ("hallucinations", 2), ("cloaked", 2),
    ("blip", 2), ("buffs", 290), ("buff_duration", 256), ("active", 2), ("build_progress", 256),
    ("pathable", 2), ("buildable", 2), ("placeholder", 2),
)
_SCREEN_NAMES = [name for name, _ in _PYSC2_SCREEN]
# Where each of this environment's layers goes in PySC2's stack.
_MODELLED = [_SCREEN_NAMES.index(name) for name in LAYERS]
_PLAYER_ID = _SCREEN_NAMES.index("player_id")
# PySC2's `features.Player` vector.
_PLAYER_NAMES = ["player_id", "minerals", "vespene", "food_used", "food_cap", "food_army",
                 "food_workers", "idle_worker_count", "army_count", "warp_gate_count", "larva_count"]


class Feature(NamedTuple):
    """One of PySC2's feature layers: its index in ``feature_screen``, name and scale."""

    index: int
    name: str
    scale: int


#: ``SCREEN_FEATURES.player_relative.index == 5``, as PySC2's ``features.SCREEN_FEATURES``.
SCREEN_FEATURES = NamedTuple("ScreenFeatures", [(name, Feature) for name in _SCREEN_NAMES])(
    *(Feature(i, name, scale) for i, (name, scale) in enumerate(_PYSC2_SCREEN)))


class PlayerRelative(enum.IntEnum):
    """PySC2's ``features.PlayerRelative``: the values of ``player_relative``."""

    NONE = 0
    SELF = 1
    ALLY = 2
    NEUTRAL = 3
    ENEMY = 4


class NamedNumpyArray(np.ndarray):
    """A numpy array whose first axis has names, as PySC2's ``named_array.NamedNumpyArray``:
    ``a.player_relative``, ``a["player_relative"]`` and ``a[5]`` are the same layer."""

    def __new__(cls, values, names: Sequence[str]):
        array = np.asarray(values).view(cls)
        array._names = {name: i for i, name in enumerate(names)}
        return array

    def __array_finalize__(self, obj):
        self._names = getattr(obj, "_names", None)

    def __getattr__(self, name: str):
        names = self.__dict__.get("_names")
        if names is not None and name in names:
            return np.asarray(self)[names[name]]
        raise AttributeError(f"{type(self).__name__} has no attribute or name {name!r}")

    def __getitem__(self, key):
        if isinstance(key, str):
            if not self._names or key not in self._names:
                raise KeyError(key)
            key = self._names[key]
        result = super().__getitem__(key)
        # A slice no longer has the first axis the names were for.
        return result.view(np.ndarray) if isinstance(result, np.ndarray) else result


class NamedDict(dict):
    """A dict with attribute access, as PySC2's ``named_array.NamedDict``."""

    def __getattr__(self, name: str):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


class StepType(enum.IntEnum):
    FIRST = 0
    MID = 1
    LAST = 2


class TimeStep(NamedTuple):
    """PySC2's ``environment.TimeStep``."""

    step_type: StepType
    reward: float
    discount: float
    observation: NamedDict

    def first(self) -> bool:
        return self.step_type == StepType.FIRST

    def mid(self) -> bool:
        return self.step_type == StepType.MID

    def last(self) -> bool:
        return self.step_type == StepType.LAST


class ArgumentType(NamedTuple):
    """An argument of a function: PySC2's type id, its name, its sizes, and for the flags
    the names of the values it takes (only the first of PySC2's is supported here)."""

    id: int
    name: str
    sizes: tuple
    values: tuple = ()


class FunctionCall(NamedTuple):
    """PySC2's ``actions.FunctionCall``: a function id and its argument lists."""

    function: int
    arguments: Sequence[Sequence[int]]


class Function(NamedTuple):
    """A function of this environment, as PySC2's ``actions.Function``: calling it makes a
    :class:`FunctionCall` (``FUNCTIONS.Attack_screen("now", (x, y))``)."""

    id: int
    name: str
    args: tuple

    def __call__(self, *args) -> FunctionCall:
        if len(args) != len(self.args):
            raise self.wrong_arguments(len(args))
        arguments = []
        for value, kind in zip(args, self.args):
            if kind.values:
                if isinstance(value, str):
                    if value not in kind.values:
                        raise ValueError(f"{self.name}: {kind.name} is one of {kind.values}, "
                                         f"not {value!r}")
                    value = kind.values.index(value)
                arguments.append([int(value)])
            else:
                arguments.append([int(v) for v in value])
        return FunctionCall(self.id, arguments)

    def wrong_arguments(self, given) -> ValueError:
        return ValueError(f"{self.name} takes {len(self.args)} arguments "
                          f"({', '.join(a.name for a in self.args)}), not {given}")

    def __str__(self) -> str:
        return f"{self.id}/{self.name} ({'; '.join(a.name for a in self.args)})"


class Functions:
    """The functions by PySC2 name (``FUNCTIONS.Attack_screen``) and by id (``FUNCTIONS[12]``)."""

    def __init__(self, functions: Sequence[Function]):
        self._by_id = {f.id: f for f in functions}
        self._by_name = {f.name: f for f in functions}

    def __getattr__(self, name: str) -> Function:
        try:
            return self.__dict__["_by_name"][name]
        except KeyError:
            raise AttributeError(f"this environment has no function {name!r} "
                                 f"(it has {', '.join(self.__dict__['_by_name'])})") from None

    def __getitem__(self, key) -> Function:
        if isinstance(key, str):
            return self._by_name[key]
        return self._by_id[int(key)]

    def __iter__(self):
        return iter(self._by_id.values())

    def __len__(self) -> int:
        return len(self._by_id)

    def __contains__(self, key) -> bool:
        return (key in self._by_name) if isinstance(key, str) else (int(key) in self._by_id)


class ValidActions(NamedTuple):
    """PySC2's ``actions.ValidActions``: the argument types and the functions."""

    types: SimpleNamespace
    functions: Functions


class Dimensions(NamedTuple):
    """PySC2's ``features.Dimensions`` (screen and minimap sizes; only the screen is used)."""

    screen: Any = None
    minimap: Any = None


class AgentInterfaceFormat(NamedTuple):
    """The part of PySC2's ``features.AgentInterfaceFormat`` this environment has."""

    feature_dimensions: Dimensions | None = None
    camera_width_world_units: float | None = None


def _types(size: int) -> SimpleNamespace:
    # PySC2's type ids; the flags take only "now" / "select" (value 0) here.
    return SimpleNamespace(
        screen=ArgumentType(0, "screen", (size, size)),
        screen2=ArgumentType(2, "screen2", (size, size)),
        queued=ArgumentType(3, "queued", (1,), ("now", "queued")),
        select_add=ArgumentType(7, "select_add", (1,), ("select", "add")),
    )


# The PySC2 arguments of each function, by PySC2's name.
_ARGUMENTS = {
    "no_op": (),
    "select_rect": ("select_add", "screen", "screen2"),
    "select_army": ("select_add",),
    "Attack_screen": ("queued", "screen"),
    "Move_screen": ("queued", "screen"),
}


def _functions(size: int) -> Functions:
    types = _types(size)
    return Functions([
        Function(id, pysc2_name, tuple(getattr(types, a) for a in _ARGUMENTS[pysc2_name]))
        for id, _name, _points, pysc2_name in _native.functions()
    ])


#: The functions with PySC2's names and ids: ``FUNCTIONS.Attack_screen.id == 12``.
FUNCTIONS = _functions(84)

#: ``from skirmish.sc2 import actions, features`` in place of PySC2's.
actions = SimpleNamespace(FUNCTIONS=FUNCTIONS, FunctionCall=FunctionCall, Function=Function,
                          ArgumentType=ArgumentType, ValidActions=ValidActions)
features = SimpleNamespace(SCREEN_FEATURES=SCREEN_FEATURES, PlayerRelative=PlayerRelative,
                           Dimensions=Dimensions, AgentInterfaceFormat=AgentInterfaceFormat)

# PySC2's SC2Env arguments that change nothing at these values, and what they are.
_NEUTRAL = {"battle_net_map": False, "realtime": False, "save_replay_episodes": 0,
            "replay_dir": None, "replay_prefix": None, "score_multiplier": None,
            "disable_fog": False, "version": None}


def _screen_size(agent_interface_format) -> int | None:
    """The square feature-screen size of a PySC2 or skirmish agent interface format."""
    aif = agent_interface_format
    if aif is None:
        return None
    if isinstance(aif, (list, tuple)) and not isinstance(aif, AgentInterfaceFormat):
        if len(aif) != 1:
            raise ValueError(f"one agent interface format (one agent), not {len(aif)}")
        aif = aif[0]
    for field in ("rgb_dimensions", "use_feature_units", "use_raw_units", "use_raw_actions",
                  "use_unit_counts", "use_camera_position"):
        if getattr(aif, field, None):
            raise ValueError(f"agent_interface_format: {field} is not supported "
                             "(this environment has feature layers only)")
    dimensions = getattr(aif, "feature_dimensions", None)
    if dimensions is None or dimensions.screen is None:
        raise ValueError("agent_interface_format needs feature_dimensions with a screen size")
    screen = dimensions.screen
    if isinstance(screen, (int, np.integer)):
        x = y = int(screen)
    elif hasattr(screen, "x"):  # PySC2's point.Point
        x, y = int(screen.x), int(screen.y)
    else:
        x, y = (int(v) for v in screen)
    if x != y:
        raise ValueError(f"the feature screen must be square, not {x}x{y}")
    return x


def _check_players(players) -> None:
    if players is None:
        return
    kinds = [type(p).__name__ for p in players]
    if kinds.count("Agent") != 1 or len(kinds) > 2 or (len(kinds) == 2 and "Bot" not in kinds):
        raise ValueError(f"players must be one Agent and at most one Bot, not {kinds}")
    if "Bot" in kinds:
        warnings.warn("the Bot plays as the scenario's built-in opponent; its race, difficulty "
                      "and build are the scenario's", stacklevel=3)


class SC2Env:
    """One agent against the built-in opponent, stepped as PySC2's ``SC2Env``:
    ``reset()`` and ``step([call])`` return a tuple of one :class:`TimeStep`.

    PySC2's arguments that have a meaning here: ``map_name`` (a shipped scenario, e.g.
    ``"8m"``, or a scenario file), ``players`` (one ``Agent``, at most one ``Bot``: the
    scenario's opponent), ``agent_interface_format`` (its square feature screen size;
    ``None`` keeps the scenario's), ``discount``, ``discount_zero_after_timeout``,
    ``step_mul``, ``game_steps_per_episode`` (game loops; ``None`` or 0: the map's own
    time limit), ``score_index`` (``None``: the map's reward, LTD2 as the reference maps
    score; ``-1``: +1 / 0 / -1 for win / draw / loss), ``random_seed`` (``None``: a random
    one), ``ensure_available_actions`` (``False``: an unavailable function plays no_op
    instead of raising) and ``visualize`` (ignored, with a warning). The others are
    accepted only at PySC2's defaults. ``reward`` and ``unit_types`` are skirmish's own.
    """

    def __init__(self, map_name: str = "8m", *, players=None, agent_interface_format=None,
                 discount: float = 1.0, discount_zero_after_timeout: bool = False,
                 visualize: bool = False, step_mul: int | None = None,
                 game_steps_per_episode: int | None = None, score_index: int | None = None,
                 random_seed: int | None = None, ensure_available_actions: bool = True,
                 reward: str | None = None, unit_types: str | None = None, **others):
        for name, value in others.items():
            if name not in _NEUTRAL:
                raise TypeError(f"SC2Env got an unexpected argument {name!r}")
            if value != _NEUTRAL[name]:
                raise ValueError(f"SC2Env: {name}={value!r} is not supported here "
                                 f"(only PySC2's default, {_NEUTRAL[name]!r})")
        _check_players(players)
        if visualize:
            warnings.warn("visualize is ignored (no SC2 renderer here; `skirmish watch` "
                          "shows a scenario)", stacklevel=2)
        if score_index not in (None, -1):
            raise ValueError(f"score_index {score_index} is not supported (None: the map's "
                             "reward; -1: win / loss)")
        if score_index == -1:
            if reward not in (None, "win_loss"):
                raise ValueError("score_index=-1 is the win_loss reward; leave reward out")
            reward = "win_loss"
        if game_steps_per_episode is not None and game_steps_per_episode < 0:
            raise ValueError(f"game_steps_per_episode must be 0 or more, not {game_steps_per_episode}")
        self._scenario = load_scenario(map_name, unit_types, _screen_size(agent_interface_format),
                                       step_mul, reward)
        info = self._scenario.info()
        self._size = info["screen_size"]
        self._step_mul = info["step_mul"]
        self._episode_loops = game_steps_per_episode or None
        self._discount = float(discount)
        self._discount_zero_after_timeout = bool(discount_zero_after_timeout)
        self._replace_invalid = not ensure_available_actions
        seed = random.SystemRandom().randrange(2**63) if random_seed is None else int(random_seed)
        self._native = _native.Env(self._scenario, seed)
        self._functions = _functions(self._size)
        self._last = True

    def observation_spec(self) -> tuple[NamedDict, ...]:
        return (NamedDict({
            "feature_screen": (len(SCREEN_FEATURES), self._size, self._size),
            "available_actions": (0,),
            "game_loop": (1,),
            "player": (len(_PLAYER_NAMES),),
        }),)

    def action_spec(self) -> tuple[ValidActions, ...]:
        return (ValidActions(_types(self._size), self._functions),)

    def reset(self) -> tuple[TimeStep, ...]:
        obs, _info = self._native.reset()
        self._last = False
        return (TimeStep(StepType.FIRST, 0.0, 0.0, self._observation(obs)),)

    def step(self, actions: Sequence[Any], step_mul: int | None = None) -> tuple[TimeStep, ...]:
        if step_mul is not None and step_mul != self._step_mul:
            raise ValueError(f"step_mul is the environment's ({self._step_mul}), not {step_mul}")
        if len(actions) != 1:
            raise ValueError(f"one FunctionCall per step (one agent), not {len(actions)}")
        if self._last:
            return self.reset()
        function_id, screen, screen2 = self._points(actions[0])
        obs, reward, terminated, truncated, _info = self._native.step(
            function_id, screen, screen2, self._replace_invalid)
        observation = self._observation(obs)
        discount = self._discount
        if terminated or truncated:
            discount = 0.0
        elif self._episode_loops and int(obs["game_loop"][0]) >= self._episode_loops:
            truncated = True
            if self._discount_zero_after_timeout:
                discount = 0.0
        self._last = terminated or truncated
        step_type = StepType.LAST if self._last else StepType.MID
        return (TimeStep(step_type, float(reward), discount, observation),)

    def close(self) -> None:
        self._native = None

    def __enter__(self) -> SC2Env:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _points(self, call) -> tuple[int, tuple | None, tuple | None]:
        """PySC2's (function, arguments) as the function id and its screen points."""
        try:
            function_id, arguments = call.function, call.arguments
        except AttributeError:
            function_id, arguments = call
        function_id = int(function_id)
        if function_id not in self._functions:
            known = ", ".join(str(f) for f in self._functions)
            raise ValueError(f"unknown function id {function_id}: this environment has {known}")
        function = self._functions[function_id]
        arguments = [[int(v) for v in a] for a in arguments]
        # The flag (always first) may be left out, as skirmish's own calls did.
        has_flag = any(a.values for a in function.args)
        if has_flag and len(arguments) == len(function.args) - 1:
            arguments = [[0]] + arguments
        if len(arguments) != len(function.args):
            raise function.wrong_arguments(repr(arguments))
        points = []
        for value, kind in zip(arguments, function.args):
            if kind.values:
                if value != [0]:
                    raise ValueError(f"{function.name}: {kind.name} {value} is not supported "
                                     f"(only [0], {kind.values[0]!r})")
            elif len(value) != 2:
                raise ValueError(f"{function.name}: {kind.name} is a point [x, y], not {value}")
            else:
                points.append((value[0], value[1]))
        points += [None, None]
        return function_id, points[0], points[1]

    def _observation(self, obs: dict[str, np.ndarray]) -> NamedDict:
        """The native observation in PySC2's shapes: PySC2's 27 screen layers (int32), the
        unmodelled ones zero and ``player_id`` from ``player_relative``."""
        size = self._size
        screen = np.zeros((len(SCREEN_FEATURES), size, size), dtype=np.int32)
        ours = obs["feature_screen"]
        screen[_MODELLED] = ours
        relative = ours[0]
        screen[_PLAYER_ID] = np.where(relative == PlayerRelative.SELF, 1,
                                      np.where(relative == PlayerRelative.ENEMY, 2, 0))
        player = np.zeros(len(_PLAYER_NAMES), dtype=np.int32)
        player[0] = 1
        player[_PLAYER_NAMES.index("army_count")] = obs["own_units"][0]
        ids = np.array([f.id for f, a in zip(self._functions, obs["available_actions"]) if a],
                       dtype=np.int32)
        return NamedDict({
            "feature_screen": NamedNumpyArray(screen, _SCREEN_NAMES),
            "available_actions": ids,
            "game_loop": obs["game_loop"],
            "player": NamedNumpyArray(player, _PLAYER_NAMES),
            "own_units": obs["own_units"],
            "enemy_units": obs["enemy_units"],
        })


class BaseAgent:
    """PySC2's ``base_agent.BaseAgent``: counts steps, episodes and reward; plays no_op."""

    def __init__(self):
        self.reward = 0
        self.episodes = 0
        self.steps = 0
        self.obs_spec = None
        self.action_spec = None

    def setup(self, obs_spec, action_spec):
        self.obs_spec = obs_spec
        self.action_spec = action_spec

    def reset(self):
        self.episodes += 1

    def step(self, obs):
        self.steps += 1
        self.reward += obs.reward
        return FunctionCall(FUNCTIONS.no_op.id, [])


def run_loop(agents, env, max_frames: int = 0, max_episodes: int = 0) -> None:
    """PySC2's ``run_loop.run_loop``: agents and an environment interact, episode by
    episode, until ``max_frames`` agent steps or ``max_episodes`` episodes (0: no limit)."""
    total_frames = total_episodes = 0
    for agent, obs_spec, act_spec in zip(agents, env.observation_spec(), env.action_spec()):
        agent.setup(obs_spec, act_spec)
    while not max_episodes or total_episodes < max_episodes:
        total_episodes += 1
        timesteps = env.reset()
        for agent in agents:
            agent.reset()
        while True:
            total_frames += 1
            actions = [agent.step(timestep) for agent, timestep in zip(agents, timesteps)]
            if max_frames and total_frames >= max_frames:
                return
            if timesteps[0].last():
                break
            timesteps = env.step(actions)
