"""The PySC2-style facade."""

import numpy as np
import pytest

from skirmish import sc2


def test_pysc2_style_loop():
    env = sc2.SC2Env("4m", seed=2)
    (step,) = env.reset()
    assert step.first() and step.discount == 1.0
    assert step.observation["available_actions"].tolist() == [0, 3, 7]
    assert sc2.FUNCTIONS.attack_screen.id == 12 and sc2.FUNCTIONS.move_screen.id == 331
    steps = 0
    while not step.last():
        obs = step.observation
        if sc2.FUNCTIONS.attack_screen.id in obs["available_actions"]:
            enemy = np.argwhere(obs["feature_screen"][sc2.SCREEN_FEATURES.player_relative] == 4)
            y, x = enemy[0]
            call = sc2.FunctionCall(12, [[0], [int(x), int(y)]])
        else:
            call = sc2.FunctionCall(sc2.FUNCTIONS.select_army.id, [[0]])
        (step,) = env.step([call])
        steps += 1
        assert step.step_type in (sc2.StepType.MID, sc2.StepType.LAST)
    assert step.discount == 0.0 and steps > 3
    # As in PySC2, a step after the last starts the next episode.
    (step,) = env.step([sc2.FunctionCall(0, [])])
    assert step.first() and step.observation["game_loop"][0] == 0


def test_facade_arguments():
    env = sc2.SC2Env("8m", seed=0)
    env.reset()
    # select_rect with and without the select_add flag.
    (a,) = env.step([sc2.FunctionCall(3, [[0], [0, 0], [83, 83]])])
    assert 12 in a.observation["available_actions"]
    env.step([sc2.FunctionCall(3, [[0, 0], [83, 83]])])
    with pytest.raises(ValueError, match="queued / select_add 1"):
        env.step([sc2.FunctionCall(12, [[1], [5, 5]])])
    with pytest.raises(ValueError, match="takes 1 screen point"):
        env.step([sc2.FunctionCall(331, [[0]])])
    with pytest.raises(ValueError, match="unknown function id 2"):
        env.step([sc2.FunctionCall(2, [])])
