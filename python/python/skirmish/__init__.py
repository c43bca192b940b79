"""skirmish: StarCraft II-style combat micro for reinforcement learning, without StarCraft II.

The Rust simulator and PySC2-shaped environment as Gymnasium environments:

- :class:`SkirmishEnv`: one environment, a ``gymnasium.Env`` (also ``gymnasium.make("skirmish/8m-v0")``);
- :class:`VecEnv`: N environments stepped in Rust on a thread pool, the GIL released
  (a ``gymnasium.vector.VectorEnv``; also ``gymnasium.make_vec("skirmish/8m-v0", ...)``);
- :mod:`skirmish.sc2`: PySC2's ``SC2Env`` API, on which PySC2 agents and ``run_loop`` run unchanged;
- :class:`ScriptedPlayer` and :func:`evaluate`: the scripted baselines and ``eval``'s score rows;
- :mod:`skirmish.wrappers`: a flat ``MultiDiscrete`` action space with the masks MaskablePPO reads.
"""

from . import _native
from ._env import FUNCTIONS, LAYERS, SkirmishEnv, Function
from ._players import ScriptedPlayer, evaluate
from ._vec import VecEnv

env_seed = _native.env_seed
shipped_scenarios = _native.shipped_scenarios

__all__ = [
    "FUNCTIONS",
    "LAYERS",
    "Function",
    "ScriptedPlayer",
    "SkirmishEnv",
    "VecEnv",
    "env_seed",
    "evaluate",
    "shipped_scenarios",
]


def _register() -> None:
    import gymnasium

    for name in _native.shipped_scenarios():
        env_id = f"skirmish/{name}-v0"
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="skirmish._env:SkirmishEnv",
            vector_entry_point="skirmish._vec:VecEnv",
            kwargs={"scenario": name},
            # The scenario's own time limit ends episodes (as truncation).
            max_episode_steps=None,
            disable_env_checker=False,
        )


_register()
