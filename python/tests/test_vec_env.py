"""VecEnv: N envs stepped in Rust equal N single envs; the GIL is released."""

import threading
import time

import gymnasium
import numpy as np
import pytest

import skirmish

ATTACK = [f.name for f in skirmish.FUNCTIONS].index("attack_screen")
SELECT_ARMY = [f.name for f in skirmish.FUNCTIONS].index("select_army")


def ra_actions(mask, rng, size=84):
    """RA batched: select_army, then attack_screen at random pixels."""
    actions = np.zeros((len(mask), 5), dtype=np.int64)
    actions[:, 0] = np.where(mask[:, ATTACK], ATTACK, SELECT_ARMY)
    actions[:, 1:3] = rng.integers(0, size, (len(mask), 2))
    return actions


@pytest.mark.parametrize("threads", [1, 2])
def test_vec_env_equals_single_envs(threads):
    n, seed, steps = 3, 5, 150
    envs = skirmish.VecEnv("4m", num_envs=n, seed=seed, threads=threads)
    singles = [skirmish.SkirmishEnv("4m", seed=skirmish.env_seed(seed, i)) for i in range(n)]
    obs, info = envs.reset()
    single_obs = [env.reset()[0] for env in singles]
    rng = np.random.default_rng(0)
    episodes_ended = 0
    for _ in range(steps):
        for key in obs:
            assert np.array_equal(obs[key], np.stack([o[key] for o in single_obs])), key
        actions = ra_actions(info["action_mask"], rng)
        obs, rewards, terminated, truncated, info = envs.step(actions)
        for i, env in enumerate(singles):
            action = {"function": int(actions[i, 0]), "screen": actions[i, 1:3], "screen2": actions[i, 3:5]}
            o, r, term, trunc, single_info = env.step(action)
            assert np.float32(r) == np.float32(rewards[i])
            assert (term, trunc) == (terminated[i], truncated[i])
            if term or trunc:
                episodes_ended += 1
                assert info["_final_obs"][i]
                final = info["final_obs"][i]
                assert np.array_equal(final["feature_screen"], o["feature_screen"])
                assert info["outcome"][i] == single_info["outcome"]
                o, _ = env.reset()
            single_obs[i] = o
    assert episodes_ended >= n, "the run covers auto-resets"
    assert envs.observation_space.contains(obs)


def test_results_do_not_depend_on_threads_and_reset_seeds():
    def run(threads):
        envs = skirmish.VecEnv("8m", num_envs=4, seed=1, threads=threads)
        obs, info = envs.reset(seed=9)
        rng = np.random.default_rng(3)
        out = []
        for _ in range(30):
            obs, rewards, *_ , info = envs.step(ra_actions(info["action_mask"], rng))
            out.append((obs["feature_screen"].copy(), rewards))
        return out

    one, two = run(1), run(2)
    for (a, ra), (b, rb) in zip(one, two):
        assert np.array_equal(a, b) and np.array_equal(ra, rb)
    # reset(seed=9): env i as a fresh env of env_seed(9, i).
    envs = skirmish.VecEnv("8m", num_envs=2, seed=1)
    obs, _ = envs.reset(seed=9)
    single, _ = skirmish.SkirmishEnv("8m", seed=skirmish.env_seed(9, 1)).reset()
    assert np.array_equal(obs["feature_screen"][1], single["feature_screen"])


def test_dict_actions_and_make_vec():
    envs = gymnasium.make_vec("skirmish/8m-v0", num_envs=2)
    assert isinstance(envs.unwrapped, skirmish.VecEnv)
    obs, info = envs.reset(seed=0)
    actions = envs.action_space.sample()
    actions["function"][:] = SELECT_ARMY
    obs, rewards, terminated, truncated, info = envs.step(actions)
    assert info["action_mask"][:, ATTACK].all()
    assert obs["feature_screen"].shape == (2, 8, 84, 84)
    envs.close()


def test_the_gil_is_released_while_envs_step():
    # Long steps: 8 envs playing up to 2,000 game loops each on one thread. An
    # episode may end (and auto-reset) inside a step, so how long one step takes
    # varies; step until the steps together are long enough to tell.
    envs = skirmish.VecEnv("8m", num_envs=8, seed=0, threads=1, step_mul=2000)
    envs.reset()
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())

    counter = threading.Thread(target=count)
    counter.start()
    windows = []
    try:
        time.sleep(0.05)
        while sum(end - start for start, end in windows) < 0.2:
            start = time.perf_counter()
            envs.step(np.zeros((8, 5), dtype=np.int64))
            windows.append((start, time.perf_counter()))
    finally:
        stop.set()
        counter.join()
    stepping = sum(end - start for start, end in windows)
    during = sum(any(start < t < end for start, end in windows) for t in ticks)
    # With the GIL held the counter could not run at all during the steps.
    assert during > 1000, (during, stepping, len(windows))


def test_an_invalid_action_plays_no_op_by_default_and_is_flagged():
    envs = skirmish.VecEnv("8m", num_envs=3, seed=0)
    twins = skirmish.VecEnv("8m", num_envs=3, seed=0)
    envs.reset()
    twins.reset()
    actions = np.zeros((3, 5), dtype=np.int64)
    actions[1, 0] = ATTACK  # nothing is selected yet: unavailable
    obs, rewards, _, _, info = envs.step(actions)
    assert info["_invalid_action"].tolist() == [False, True, False]
    assert "attack_screen (12) is not available" in info["invalid_action"][1]
    twin_obs, twin_rewards, _, _, twin_info = twins.step(np.zeros((3, 5), dtype=np.int64))
    assert np.array_equal(obs["feature_screen"], twin_obs["feature_screen"])
    assert np.array_equal(rewards, twin_rewards) and "invalid_action" not in twin_info


def test_check_vector_env_passes_with_default_arguments():
    # Sampled batched actions, unavailable functions among them, all step.
    envs = gymnasium.make_vec("skirmish/4m-v0", num_envs=3)
    envs.reset(seed=0)
    for _ in range(40):
        obs, *_ = envs.step(envs.action_space.sample())
        assert envs.observation_space.contains(obs)
    envs.close()


def test_stacked_screens_are_recycled_without_aliasing():
    # Each step's screen is a buffer of its own while held; one let go is reused later.
    envs = skirmish.VecEnv("4m", num_envs=2, seed=0)
    obs, _ = envs.reset(seed=0)
    held = [obs["feature_screen"]]
    copies = [obs["feature_screen"].copy()]
    actions = np.full((2, 5), 0, dtype=np.int64)
    actions[:, 0] = SELECT_ARMY
    for _ in range(6):
        obs, *_ = envs.step(actions)
        held.append(obs["feature_screen"])
        copies.append(obs["feature_screen"].copy())
    for array, copy in zip(held, copies):
        assert np.array_equal(array, copy)
    del held, obs
    for _ in range(6):
        obs, *_ = envs.step(actions)
    single = skirmish.SkirmishEnv("4m", seed=skirmish.env_seed(0, 1))
    single.reset()
    for _ in range(12):
        single_obs, *_ = single.step({"function": SELECT_ARMY})
    assert np.array_equal(obs["feature_screen"][1], single_obs["feature_screen"])
