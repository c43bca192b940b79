"""skirmish.smac: SMAC's StarCraft2Env as SMAC's own code drives it, PettingZoo's API
test on every map, and the vectorised form."""

import numpy as np
import pytest

from skirmish.smac import MAPS, StarCraft2Env, VecEnv, parallel_env


def smac_readme_loop(env_class, n_episodes=2):
    """SMAC's README example (random agents), with only the import changed."""
    env = env_class(map_name="8m")
    env_info = env.get_env_info()
    n_actions = env_info["n_actions"]
    n_agents = env_info["n_agents"]
    rewards = []
    for e in range(n_episodes):
        env.reset()
        terminated = False
        episode_reward = 0
        while not terminated:
            obs = env.get_obs()
            state = env.get_state()
            actions = []
            for agent_id in range(n_agents):
                avail_actions = env.get_avail_agent_actions(agent_id)
                avail_actions_ind = np.nonzero(avail_actions)[0]
                action = np.random.choice(avail_actions_ind)
                actions.append(action)
            reward, terminated, _ = env.step(actions)
            episode_reward += reward
        rewards.append(episode_reward)
    env.close()
    return env_info, rewards


def test_smacs_readme_loop_runs_with_only_the_import_changed():
    np.random.seed(0)
    info, rewards = smac_readme_loop(StarCraft2Env)
    assert info["obs_shape"] == 80 and info["state_shape"] == 168
    assert info["n_actions"] == 14 and info["n_agents"] == 8 and info["episode_limit"] == 120
    assert len(rewards) == 2 and all(0.0 <= r <= 20.0 for r in rewards)


def test_reset_step_and_vectors_have_smacs_shapes_and_types():
    env = StarCraft2Env(map_name="3s_vs_3z", seed=3)
    obs, state = env.reset()
    assert len(obs) == 3 and obs[0].shape == (36,) and obs[0].dtype == np.float32
    assert state.shape == (54,) and env.get_env_info()["agent_features"][-1] == "shield"
    assert env.get_avail_agent_actions(0)[:2] == [0, 1]
    reward, terminated, info = env.step([1, 1, 1])
    assert isinstance(reward, float) and terminated is False
    assert info == {"battle_won": False, "dead_allies": 0, "dead_enemies": 0}
    np.testing.assert_array_equal(env.get_obs_agent(1), env.get_obs()[1])


def test_bad_actions_and_unsupported_options_are_refused_with_a_message():
    env = StarCraft2Env(map_name="3m")
    env.reset()
    with pytest.raises(ValueError, match="agent 2 cannot perform action 0"):
        env.step([1, 1, 0])
    with pytest.raises(ValueError, match="3 actions given|2 actions given"):
        env.step([1, 1])
    with pytest.raises(ValueError, match="unknown SMAC map"):
        StarCraft2Env(map_name="corridor")
    with pytest.raises(ValueError, match="obs_pathing_grid"):
        StarCraft2Env(map_name="3m", obs_pathing_grid=True)
    with pytest.raises(ValueError, match="step_mul 0 is out of range"):
        StarCraft2Env(map_name="3m", step_mul=0)


def test_the_same_seed_plays_the_same_episode():
    def episode(seed):
        env = StarCraft2Env(map_name="5m_vs_6m", seed=seed)
        env.reset()
        rng = np.random.default_rng(seed)
        rewards, terminated = [], False
        while not terminated:
            avail = env.get_avail_actions()
            actions = [rng.choice(np.nonzero(a)[0]) for a in avail]
            reward, terminated, info = env.step(actions)
            rewards.append(reward)
        return rewards, env.get_stats()

    assert episode(1) == episode(1)


@pytest.mark.parametrize("map_name", MAPS)
def test_pettingzoo_parallel_api_test_passes(map_name):
    pettingzoo_test = pytest.importorskip("pettingzoo.test")
    pettingzoo_test.parallel_api_test(parallel_env(map_name), num_cycles=200)


def test_parallel_env_replaces_an_unavailable_action_and_says_so():
    env = parallel_env("3m", seed=0)
    observations, _ = env.reset(seed=0)
    assert set(observations) == set(env.possible_agents)
    _, rewards, _, _, infos = env.step({agent: 6 for agent in env.agents})
    assert "cannot perform action 6" in infos["agent_0"]["invalid_action"]
    strict = parallel_env("3m", strict=True)
    strict.reset()
    with pytest.raises(ValueError, match="cannot perform action 6"):
        strict.step({agent: 6 for agent in strict.agents})


def test_vec_env_steps_many_maps_in_rust_and_restarts_ended_episodes():
    vec = VecEnv("3m", num_envs=4, seed=2, threads=2)
    obs, state, avail = vec.reset()
    assert obs.shape == (4, 3, 30) and state.shape == (4, 48) and avail.shape == (4, 3, 9)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(200):
        actions = np.array([[rng.choice(np.nonzero(a)[0]) for a in env] for env in avail])
        rewards, terminated, won, obs, state, avail = vec.step(actions)
        ended += int(terminated.sum())
    stats = vec.get_stats()
    assert ended >= 4 and stats["battles_game"] == ended
    assert stats.keys() == StarCraft2Env(map_name="3m").get_stats().keys()
    # The same seeds on one thread play the same.
    one = VecEnv("3m", num_envs=4, seed=2, threads=1)
    np.testing.assert_array_equal(one.reset()[1], VecEnv("3m", num_envs=4, seed=2, threads=2).reset()[1])
    with pytest.raises(ValueError, match="env 0: agent 0 cannot perform action 0"):
        one.step(np.zeros((4, 3), dtype=np.int64))


def test_the_python_bench_measures_smac_from_rust_python_and_the_vec_env(capsys):
    from skirmish import bench

    report = bench.main(["--smac", "3m", "--seconds", "0.2", "--rounds", "1", "--envs", "4", "--json"])
    assert report["map"] == "3m"
    for key in ("rust_env_steps_per_s", "python_env_steps_per_s", "vec_1_thread_env_steps_per_s"):
        assert report[key] > 0
