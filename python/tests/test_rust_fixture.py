"""The Python package against the Rust env: a fixture written by the Rust tests
(tests/python_fixture.rs) holds seeded episodes (actions, rewards, step types, outcomes and
a CRC-32 of every observation's bytes) and eval score rows."""

import json
import zlib
from pathlib import Path

import numpy as np
import pytest

import skirmish

FIXTURE = json.loads((Path(__file__).parent / "fixtures" / "rust_env.json").read_text())
EPISODES = FIXTURE["episodes"]


def check_observation(obs, expected):
    assert obs["feature_screen"].dtype == np.uint8
    assert zlib.crc32(obs["feature_screen"].tobytes()) == expected["crc32"]
    assert obs["available_actions"].tolist() == expected["available"]
    assert int(obs["game_loop"][0]) == expected["game_loop"]
    assert int(obs["own_units"][0]) == expected["own_units"]
    assert int(obs["enemy_units"][0]) == expected["enemy_units"]


def as_action(encoded):
    function_id, x, y, x2, y2 = encoded
    return {"function_id": function_id, "screen": (x, y), "screen2": (x2, y2)}


@pytest.mark.parametrize("episode", EPISODES, ids=lambda e: f"{e['scenario']}-{e['player']}")
def test_seeded_episode_equals_the_rust_env(episode):
    env = skirmish.SkirmishEnv(episode["scenario"], seed=episode["seed"])
    steps = episode["steps"]
    obs, info = env.reset()
    check_observation(obs, steps[0])
    assert len(steps) > 10
    for expected in steps[1:]:
        obs, reward, terminated, truncated, info = env.step(as_action(expected["action"]))
        check_observation(obs, expected)
        assert np.float32(reward) == np.float32(expected["reward"])
        assert (terminated or truncated) == (expected["step_type"] == "last")
        assert truncated == expected["truncated"]
        assert info.get("outcome") == expected["outcome"]
    assert terminated or truncated


def test_reset_with_the_seed_replays_the_episode():
    episode = EPISODES[0]
    env = skirmish.SkirmishEnv(episode["scenario"], seed=999)
    env.reset()
    env.step({"function": 2, "screen": (0, 0), "screen2": (0, 0)})
    obs, _ = env.reset(seed=episode["seed"])
    check_observation(obs, episode["steps"][0])
    for expected in episode["steps"][1:20]:
        obs, reward, *_ = env.step(as_action(expected["action"]))
        check_observation(obs, expected)
        assert np.float32(reward) == np.float32(expected["reward"])


@pytest.mark.parametrize("episode", EPISODES, ids=lambda e: f"{e['scenario']}-{e['player']}")
def test_scripted_players_act_as_the_rust_players(episode):
    # The fixture's actions came from the Rust players seeded as below.
    seeds = {"R": 1, "AWN": 0, "RA": 2}
    player = skirmish.ScriptedPlayer(episode["player"], seed=seeds[episode["player"]])
    env = skirmish.SkirmishEnv(episode["scenario"], seed=episode["seed"])
    obs, _ = env.reset()
    for expected in episode["steps"][1:]:
        action = player(obs)
        function_id, *points = expected["action"]
        assert skirmish.FUNCTIONS[action["function"]].id == function_id
        taken = skirmish.FUNCTIONS[action["function"]].points
        flat = [*action["screen"], *action["screen2"]][: 2 * taken]
        assert flat == points[: 2 * taken]
        obs, *_ = env.step(action)


@pytest.mark.parametrize("row", FIXTURE["eval"]["rows"], ids=lambda r: f"{r['scenario']}-{r['player']}")
def test_evaluate_gives_the_command_lines_rows(row):
    got = skirmish.evaluate(row["player"], row["scenario"], episodes=FIXTURE["eval"]["episodes"],
                            seed=FIXTURE["eval"]["seed"], threads=2)
    assert got == row


def test_evaluate_a_python_callable():
    rows = {(r["scenario"], r["player"]): r for r in FIXTURE["eval"]["rows"]}
    # AWN and NA use no random numbers: the Python callable plays the same episodes.
    for name in ("AWN", "NA"):
        got = skirmish.evaluate(skirmish.ScriptedPlayer(name), "4m", episodes=FIXTURE["eval"]["episodes"],
                                seed=FIXTURE["eval"]["seed"], name=name)
        assert got == rows[("4m", name)]
