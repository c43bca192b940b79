"""Bad input raises a Python exception carrying the Rust error's message."""

from pathlib import Path

import numpy as np
import pytest

import skirmish
from skirmish import _native

ATTACK = [f.name for f in skirmish.FUNCTIONS].index("attack_screen")


def test_unknown_scenario():
    with pytest.raises(ValueError, match="no-such-scenario"):
        skirmish.SkirmishEnv("no-such-scenario")


def test_malformed_scenario_file_names_file_line_and_field(tmp_path):
    original = scenario_text("8m")
    text = original.replace("step_mul = 8", "step_mul = -3")
    assert text != original
    path = tmp_path / "broken.toml"
    path.write_text(text)
    with pytest.raises(ValueError) as error:
        skirmish.SkirmishEnv(str(path))
    message = str(error.value)
    assert "broken.toml" in message and "step_mul" in message
    path.write_text("this is = = not toml")
    with pytest.raises(ValueError, match="broken.toml"):
        skirmish.VecEnv(str(path), num_envs=2)


def scenario_text(name):
    return (Path(__file__).resolve().parents[2] / "scenarios" / f"{name}.toml").read_text()


def test_bad_unit_types_file(tmp_path):
    path = tmp_path / "units.toml"
    path.write_text("[Marine]\nhp = 'many'\n")
    with pytest.raises(ValueError, match="units.toml"):
        skirmish.SkirmishEnv("8m", unit_types=str(path))


def test_bad_overrides():
    with pytest.raises(ValueError, match="screen_size 2"):
        skirmish.SkirmishEnv("8m", screen_size=2)
    with pytest.raises(ValueError, match="unknown reward"):
        skirmish.SkirmishEnv("8m", reward="gold")
    with pytest.raises(ValueError, match="num_envs"):
        skirmish.VecEnv("8m", num_envs=0)


def test_invalid_actions_change_nothing():
    env = skirmish.SkirmishEnv("8m", seed=0, invalid_action="raise")
    obs, _ = env.reset()
    with pytest.raises(ValueError, match=r"attack_screen \(12\) is not available now \(available: no_op \(0\), select_rect \(3\), select_army \(7\)\)"):
        env.step({"function": ATTACK, "screen": (10, 10)})
    with pytest.raises(ValueError, match="off the 84x84 screen"):
        env.step({"function": 1, "screen": (0, 0), "screen2": (84, 3)})
    with pytest.raises(ValueError, match="off the 84x84 screen"):
        env.step({"function": 1, "screen": (-1, 0), "screen2": (3, 3)})
    with pytest.raises(ValueError, match="out of range"):
        env.step({"function": 7})
    with pytest.raises(ValueError, match="unknown function id 5"):
        env.step({"function_id": 5})
    with pytest.raises(ValueError, match="takes 2 screen point"):
        env.step({"function": 1, "screen": (0, 0)})
    with pytest.raises(ValueError, match="two integers"):
        env.step({"function": 1, "screen": (0.5, 0), "screen2": (1, 1)})
    with pytest.raises(ValueError, match="5 integers"):
        env.step([1, 2, 3])
    # Nothing changed: the next valid step is the env's first.
    obs2, *_ = env.step({"function": 0})
    fresh = skirmish.SkirmishEnv("8m", seed=0, invalid_action="raise")
    fresh.reset()
    obs3, *_ = fresh.step({"function": 0})
    assert np.array_equal(obs2["feature_screen"], obs3["feature_screen"])


def test_vec_env_bad_actions():
    envs = skirmish.VecEnv("8m", num_envs=3, seed=0, invalid_action="raise")
    envs.reset()
    with pytest.raises(ValueError, match=r"shape \(3, 5\)"):
        envs.step(np.zeros((2, 5), dtype=np.int64))
    with pytest.raises(ValueError, match="integers"):
        envs.step(np.zeros((3, 5), dtype=np.float32))
    actions = np.zeros((3, 5), dtype=np.int64)
    actions[1, 0] = ATTACK
    with pytest.raises(ValueError, match=r"env 1: function attack_screen \(12\) is not available"):
        envs.step(actions)
    actions[1] = [1, 0, 0, 90, 0]
    with pytest.raises(ValueError, match="env 1: point \\(90, 0\\) is off the 84x84 screen"):
        envs.step(actions)
    # No env stepped.
    obs, *_ = envs.step(np.zeros((3, 5), dtype=np.int64))
    assert obs["game_loop"][:, 0].tolist() == [8, 8, 8]


def test_evaluate_errors():
    with pytest.raises(ValueError, match="unknown player"):
        skirmish.evaluate("XYZ", "4m", episodes=2)

    def raises(obs):
        raise KeyError("from the callable")

    with pytest.raises(KeyError, match="from the callable"):
        skirmish.evaluate(raises, "4m", episodes=4)

    def unavailable(obs):
        return {"function": ATTACK, "screen": (1, 1)}

    with pytest.raises(ValueError, match="not available"):
        skirmish.evaluate(unavailable, "4m", episodes=4)


def test_a_panic_does_not_cross_the_boundary():
    with pytest.raises(RuntimeError, match="internal error in skirmish.*a deliberate panic"):
        _native._panic_for_test()


def test_vec_env_function_index_outside_the_action_space_raises_in_either_mode():
    for mode in ("no_op", "raise"):
        envs = skirmish.VecEnv("8m", num_envs=2, seed=0, invalid_action=mode)
        envs.reset()
        actions = np.zeros((2, 5), dtype=np.int64)
        actions[1, 0] = 5
        with pytest.raises(ValueError, match=r"env 1: function index 5 is out of range \(0 to 4"):
            envs.step(actions)
