"""SkirmishEnv as a Gymnasium environment."""

from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import skirmish

ATTACK = [f.name for f in skirmish.FUNCTIONS].index("attack_screen")
SELECT_ARMY = [f.name for f in skirmish.FUNCTIONS].index("select_army")


@pytest.mark.parametrize("scenario", ["8m", "4s", "4z", "4-32m"])
def test_check_env_passes_with_default_arguments(scenario):
    # check_env steps with sampled actions, unavailable functions among them: the default
    # replaces those by no_op.
    check_env(skirmish.SkirmishEnv(scenario))
    check_env(gymnasium.make(f"skirmish/{scenario}-v0").unwrapped)
    env = gymnasium.make(f"skirmish/{scenario}-v0", render_mode="rgb_array").unwrapped
    assert isinstance(env, skirmish.SkirmishEnv)
    check_env(env, skip_render_check=False)


def test_spaces_and_first_observation():
    env = skirmish.SkirmishEnv("8m", seed=0)
    obs, info = env.reset()
    assert env.observation_space.contains(obs)
    assert obs["feature_screen"].shape == (8, 84, 84)
    assert skirmish.LAYERS[0] == "player_relative" and skirmish.LAYERS[6] == "unit_type"
    relative = obs["feature_screen"][0]
    assert set(np.unique(relative)) == {0, 1, 4}
    # Marines (SC2 id 48), 8 a side, nothing selected: no_op, select_rect, select_army.
    assert set(np.unique(obs["feature_screen"][6])) == {0, 48}
    assert (obs["own_units"][0], obs["enemy_units"][0], obs["game_loop"][0]) == (8, 8, 0)
    assert info["action_mask"].tolist() == [True, True, True, False, False]
    assert [f.id for f in skirmish.FUNCTIONS] == [0, 3, 7, 12, 331]


def test_an_episode_to_its_end():
    env = skirmish.SkirmishEnv("4m", seed=3)
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step({"function": SELECT_ARMY})
    assert info["action_mask"][ATTACK] and obs["feature_screen"][1].max() == 1
    total, steps = reward, 1
    while not (terminated or truncated):
        enemy = np.argwhere(obs["feature_screen"][0] == 4)
        y, x = enemy[0]
        obs, reward, terminated, truncated, info = env.step({"function": ATTACK, "screen": (x, y)})
        total += reward
        steps += 1
    assert info["outcome"] in ("win", "draw", "loss")
    assert obs["game_loop"][0] == steps * env.step_mul or terminated
    if info["outcome"] == "win" and terminated:
        assert obs["enemy_units"][0] == 0
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"function": 0})
    obs, _ = env.reset()
    assert obs["game_loop"][0] == 0


def test_time_limit_is_truncation(tmp_path):
    # 8m with a 2 game-second time limit: both armies stand when it runs out.
    text = (Path(__file__).resolve().parents[2] / "scenarios" / "8m.toml").read_text()
    path = tmp_path / "8m-short.toml"
    path.write_text(text.replace("time_limit_game_s = 45", "time_limit_game_s = 2"))
    env = skirmish.SkirmishEnv(str(path), seed=0, reward="win_loss")
    env.reset()
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step({"function": 0})
        steps += 1
    assert truncated and not terminated
    assert steps == -(-(2 * 16) // 8)  # 16 game loops a game second
    assert obs["own_units"][0] == 8 and obs["enemy_units"][0] == 8
    # Decided on health + shields; win_loss pays it on the last step.
    assert reward == {"win": 1.0, "draw": 0.0, "loss": -1.0}[info["outcome"]]
    # Played to the end (NA), 4m ends by elimination: terminated.
    env = skirmish.SkirmishEnv("4m", seed=0)
    env.reset()
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step({"function": 0})
    assert terminated and not truncated
    assert min(obs["own_units"][0], obs["enemy_units"][0]) == 0


def test_overrides_and_render():
    env = skirmish.SkirmishEnv("8m", seed=0, screen_size=32, render_mode="rgb_array")
    obs, _ = env.reset()
    assert obs["feature_screen"].shape == (8, 32, 32)
    image = env.render()
    assert image.shape == (32, 32, 3) and image.dtype == np.uint8
    assert image[..., 1].max() > 0 and image[..., 0].max() > 0
    assert env.action_space["screen"].nvec.tolist() == [32, 32]


def test_an_invalid_action_plays_no_op_by_default_and_is_flagged():
    env = skirmish.SkirmishEnv("8m", seed=0)
    obs, _ = env.reset()
    obs2, reward, terminated, truncated, info = env.step({"function": ATTACK, "screen": (3, 3)})
    assert "attack_screen (12) is not available" in info["invalid_action"]
    assert obs2["game_loop"][0] == env.step_mul
    # The same as stepping no_op.
    twin = skirmish.SkirmishEnv("8m", seed=0)
    twin.reset()
    obs3, reward3, *_, info3 = twin.step({"function": 0})
    assert np.array_equal(obs2["feature_screen"], obs3["feature_screen"]) and reward == reward3
    assert "invalid_action" not in info3
    with pytest.raises(ValueError, match="invalid_action must be one of"):
        skirmish.SkirmishEnv("8m", invalid_action="ignore")


def test_gymnasium_make():
    env = gymnasium.make("skirmish/8m-v0", seed=4)
    obs, info = env.reset(seed=4)
    assert obs["feature_screen"].shape == (8, 84, 84)
    direct = skirmish.SkirmishEnv("8m", seed=4)
    obs_direct, _ = direct.reset()
    assert np.array_equal(obs["feature_screen"], obs_direct["feature_screen"])
    env.close()


def test_sb3_style_flat_actions_and_masks():
    from skirmish.wrappers import FlatActions

    env = FlatActions(skirmish.SkirmishEnv("8m", seed=0))
    obs, info = env.reset()
    assert env.action_space.nvec.tolist() == [5, 84, 84, 84, 84]
    mask = env.action_masks()
    assert mask.shape == (5 + 4 * 84,) and mask.dtype == bool
    assert mask[:5].tolist() == [True, True, True, False, False] and mask[5:].all()
    obs, reward, terminated, truncated, info = env.step(np.array([SELECT_ARMY, 0, 0, 0, 0]))
    assert info["action_mask"][:5].tolist() == [True, True, True, True, True]
