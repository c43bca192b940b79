"""The PySC2 facade: PySC2-style agents run on skirmish.sc2.SC2Env unchanged."""

import numpy as np
import pytest

from skirmish import sc2


class AttackWeakestNearest(sc2.BaseAgent):
    """A scripted agent in PySC2's terms (here the facade's names): select the army, then
    attack the enemy pixel with the fewest hit points, nearest the army's centre (AWN)."""

    def step(self, obs):
        super().step(obs)
        screen = obs.observation.feature_screen
        if sc2.FUNCTIONS.Attack_screen.id in obs.observation.available_actions:
            enemy = screen.player_relative == sc2.PlayerRelative.ENEMY
            if not enemy.any():
                return sc2.FUNCTIONS.no_op()
            own_y, own_x = (screen.player_relative == sc2.PlayerRelative.SELF).nonzero()
            y, x = enemy.nonzero()
            distance = (x - own_x.mean()) ** 2 + (y - own_y.mean()) ** 2
            best = np.lexsort((distance, screen.unit_hit_points[y, x]))[0]
            return sc2.FUNCTIONS.Attack_screen("now", (x[best], y[best]))
        if sc2.FUNCTIONS.select_army.id in obs.observation.available_actions:
            return sc2.FUNCTIONS.select_army("select")
        return sc2.FUNCTIONS.no_op()


class Outcomes:
    """Wraps an agent and counts the last steps' rewards (win / loss with score_index=-1)."""

    def __init__(self, agent):
        self.agent, self.rewards = agent, []

    def __getattr__(self, name):
        return getattr(self.agent, name)

    def step(self, obs):
        if obs.last():
            self.rewards.append(obs.reward)
        return self.agent.step(obs)


def test_a_pysc2_style_agent_wins_through_run_loop():
    env = sc2.SC2Env(map_name="8m", score_index=-1, random_seed=0,
                     agent_interface_format=sc2.AgentInterfaceFormat(
                         feature_dimensions=sc2.Dimensions(screen=84, minimap=64)))
    agent = Outcomes(AttackWeakestNearest())
    sc2.run_loop([agent], env, max_episodes=8)
    assert len(agent.rewards) == 8 and agent.episodes == 8
    assert agent.rewards.count(1) >= 2, agent.rewards


def test_timesteps_and_observations_have_pysc2_s_shapes():
    env = sc2.SC2Env(map_name="4m", random_seed=2)
    (spec,) = env.observation_spec()
    assert spec.feature_screen == (27, 84, 84)
    (step,) = env.reset()
    assert step.first() and step.discount == 0.0 and step.reward == 0.0
    obs = step.observation
    assert obs.available_actions.tolist() == [0, 3, 7]
    screen = obs["feature_screen"]
    assert screen.shape == (27, 84, 84) and screen.dtype == np.int32
    relative = screen[sc2.SCREEN_FEATURES.player_relative.index]
    assert np.array_equal(relative, screen.player_relative)
    assert np.array_equal(relative, screen["player_relative"])
    assert set(np.unique(relative)) == {0, 1, 4}
    assert np.array_equal(screen.player_id > 0, relative > 0)
    assert set(np.unique(screen.unit_type)) == {0, 48} and screen.unit_energy.max() == 0
    assert obs.player.player_id == 1 and obs.player.army_count == 4
    (step,) = env.step([sc2.FUNCTIONS.select_army("select")])
    assert step.mid() and step.discount == 1.0
    assert sc2.FUNCTIONS.Attack_screen.id in step.observation.available_actions
    (functions,) = env.action_spec()
    assert [f.name for f in functions.functions] == [
        "no_op", "select_rect", "select_army", "Attack_screen", "Move_screen"]
    assert functions.functions[12].args[1].sizes == (84, 84)


def test_calls_in_every_accepted_form():
    env = sc2.SC2Env(map_name="8m", random_seed=0)
    env.reset()
    (a,) = env.step([sc2.FunctionCall(3, [[0], [0, 0], [83, 83]])])
    assert 12 in a.observation["available_actions"]
    env.step([sc2.FunctionCall(3, [[0, 0], [83, 83]])])  # the flag left out
    env.step([(12, [[0], [40, 42]])])  # a plain tuple
    assert sc2.FUNCTIONS.Attack_screen("now", (5, 6)) == (12, [[0], [5, 6]])
    assert sc2.FUNCTIONS.Attack_screen("queued", (5, 6)) == (12, [[1], [5, 6]])
    with pytest.raises(ValueError, match="queued is one of"):
        sc2.FUNCTIONS.Attack_screen("later", (5, 6))
    with pytest.raises(ValueError, match=r"queued \[1\] is not supported"):
        env.step([sc2.FunctionCall(12, [[1], [5, 5]])])
    with pytest.raises(ValueError, match=r"Move_screen: screen is a point \[x, y\], not \[0\]"):
        env.step([sc2.FunctionCall(331, [[0]])])
    with pytest.raises(ValueError, match="Move_screen takes 2 arguments"):
        env.step([sc2.FunctionCall(331, [[0], [1, 1], [2, 2]])])
    with pytest.raises(ValueError, match="unknown function id 2"):
        env.step([sc2.FunctionCall(2, [])])
    with pytest.raises(AttributeError, match="no function 'Build_Barracks_screen'"):
        sc2.FUNCTIONS.Build_Barracks_screen


def test_unavailable_functions_raise_unless_not_ensured():
    env = sc2.SC2Env(map_name="8m", random_seed=0)
    env.reset()
    with pytest.raises(ValueError, match="Attack_screen|attack_screen"):
        env.step([sc2.FUNCTIONS.Attack_screen("now", (5, 5))])
    lenient = sc2.SC2Env(map_name="8m", random_seed=0, ensure_available_actions=False)
    lenient.reset()
    (step,) = lenient.step([sc2.FUNCTIONS.Attack_screen("now", (5, 5))])
    assert step.mid() and step.observation.game_loop[0] == 8


def test_episode_ends_and_restarts_as_pysc2_s():
    env = sc2.SC2Env(map_name="4m", random_seed=1, game_steps_per_episode=80,
                     discount_zero_after_timeout=True)
    (step,) = env.reset()
    steps = 0
    while not step.last():
        (step,) = env.step([sc2.FUNCTIONS.no_op()])
        steps += 1
    assert steps == 10 and step.discount == 0.0 and step.observation.game_loop[0] == 80
    # A step after the last starts the next episode.
    (step,) = env.step([sc2.FUNCTIONS.no_op()])
    assert step.first() and step.observation.game_loop[0] == 0


def test_the_constructor_takes_pysc2_s_arguments_and_names_the_rest():
    with pytest.warns(UserWarning, match="visualize is ignored"):
        sc2.SC2Env(map_name="4m", visualize=True, random_seed=0)
    env = sc2.SC2Env(map_name="4m", step_mul=4, realtime=False, disable_fog=False,
                     agent_interface_format=[sc2.AgentInterfaceFormat(sc2.Dimensions(screen=(32, 32)))])
    env.reset()
    (step,) = env.step([sc2.FUNCTIONS.no_op()])
    assert step.observation.game_loop[0] == 4 and step.observation.feature_screen.shape == (27, 32, 32)
    with pytest.raises(TypeError, match="unexpected argument 'seed'"):
        sc2.SC2Env(map_name="4m", seed=3)
    with pytest.raises(ValueError, match="realtime=True is not supported"):
        sc2.SC2Env(map_name="4m", realtime=True)
    with pytest.raises(ValueError, match="must be square"):
        sc2.SC2Env(map_name="4m", agent_interface_format=sc2.AgentInterfaceFormat(sc2.Dimensions(screen=(64, 48))))
    with pytest.raises(ValueError, match="score_index 3"):
        sc2.SC2Env(map_name="4m", score_index=3)


def test_pysc2_s_own_agents_and_run_loop_run_unmodified(pysc2):
    features, sc2_env = pysc2["features"], pysc2["sc2_env"]
    interface = features.AgentInterfaceFormat(
        feature_dimensions=features.Dimensions(screen=84, minimap=64))
    with pytest.warns(UserWarning, match="built-in opponent"):
        env = sc2.SC2Env(
            map_name="8m",
            players=[sc2_env.Agent(sc2_env.Race.terran),
                     sc2_env.Bot(sc2_env.Race.terran, sc2_env.Difficulty.very_easy)],
            agent_interface_format=interface, step_mul=8, game_steps_per_episode=0,
            visualize=False, score_index=-1, random_seed=0)
    # An agent written against PySC2's own modules wins some.
    actions, PlayerRelative = pysc2["actions"], features.PlayerRelative

    class PySC2AttackWeakestNearest(pysc2["base_agent"].BaseAgent):
        def step(self, obs):
            super().step(obs)
            screen = obs.observation.feature_screen
            if actions.FUNCTIONS.Attack_screen.id in obs.observation.available_actions:
                enemy = screen.player_relative == PlayerRelative.ENEMY
                if not enemy.any():
                    return actions.FUNCTIONS.no_op()
                own_y, own_x = (screen.player_relative == PlayerRelative.SELF).nonzero()
                y, x = enemy.nonzero()
                distance = (x - own_x.mean()) ** 2 + (y - own_y.mean()) ** 2
                best = np.lexsort((distance, screen.unit_hit_points[y, x]))[0]
                return actions.FUNCTIONS.Attack_screen("now", (x[best], y[best]))
            return actions.FUNCTIONS.select_army("select")

    agent = Outcomes(PySC2AttackWeakestNearest())
    pysc2["run_loop"].run_loop([agent], env, max_episodes=8)
    assert len(agent.rewards) == 8 and agent.rewards.count(1) >= 2, agent.rewards
    # PySC2's DefeatRoaches (it attacks the southernmost enemy pixel, which on 8m rarely
    # wins) plays whole episodes.
    scripted = Outcomes(pysc2["scripted_agent"].DefeatRoaches())
    pysc2["run_loop"].run_loop([scripted], env, max_episodes=3)
    assert len(scripted.rewards) == 3 and set(scripted.rewards) <= {-1.0, 0.0, 1.0}
    # PySC2's random agent draws every argument from action_spec: all of them step.
    np.random.seed(0)
    random_agent = pysc2["random_agent"].RandomAgent()
    pysc2["run_loop"].run_loop([random_agent], env, max_frames=300)
    assert random_agent.steps == 300


def test_pysc2_s_function_calls_are_taken(pysc2):
    actions = pysc2["actions"]
    env = sc2.SC2Env(map_name="8m", random_seed=0)
    env.reset()
    (step,) = env.step([actions.FUNCTIONS.select_army("select")])
    assert actions.FUNCTIONS.Attack_screen.id in step.observation.available_actions
    (step,) = env.step([actions.FUNCTIONS.Attack_screen("now", [40, 40])])
    assert step.mid()
    with pytest.raises(ValueError, match="unknown function id 2"):
        env.step([actions.FUNCTIONS.select_point("select", [1, 1])])
