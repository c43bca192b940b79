//! SMAC's interface on real battles: the vector sizes SMAC gives each map, availability,
//! rejected actions, the reward and the episode's end, determinism, and a focus-fire
//! script that wins where doing nothing loses.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use skirmish::smac::{
    SMAC_MAPS, SmacActionError, SmacEnv, SmacMap, SmacOptions, SmacStats, SmacStep,
};

fn env(map: &str, seed: u64) -> SmacEnv {
    let mut env = SmacEnv::new(SmacMap::named(map).unwrap(), seed, SmacOptions::default());
    env.reset();
    env
}

/// A uniformly random available action per agent (SMAC's README loop).
fn random_actions(env: &SmacEnv, rng: &mut Pcg64Mcg) -> Vec<usize> {
    (0..env.n_agents())
        .map(|agent| {
            let avail: Vec<usize> = (0..env.n_actions())
                .filter(|a| env.avail_agent_actions(agent)[*a])
                .collect();
            avail[rng.random_range(0..avail.len())]
        })
        .collect()
}

fn play(env: &mut SmacEnv, policy: &mut dyn FnMut(&SmacEnv) -> Vec<usize>) -> (f32, SmacStep) {
    let mut total = 0.0;
    loop {
        let step = env.step(&policy(env)).unwrap();
        total += step.reward;
        if step.terminated {
            return (total, step);
        }
    }
}

#[test]
fn every_smac_scenario_file_is_a_map_and_loads_as_embedded() {
    let types = skirmish::scenario::UnitTypes::shipped();
    let mut names: Vec<String> = std::fs::read_dir("scenarios/smac")
        .unwrap()
        .map(|entry| {
            let path = entry.unwrap().path();
            let name = path.file_stem().unwrap().to_string_lossy().to_string();
            let from_disk = skirmish::scenario::Scenario::load(&path, &types).unwrap();
            let embedded = SmacMap::named(&name).unwrap().scenario();
            assert_eq!(from_disk.name, embedded.name);
            assert_eq!(
                (from_disk.player, from_disk.enemy),
                (embedded.player, embedded.enemy)
            );
            name
        })
        .collect();
    names.sort();
    let mut maps: Vec<String> = SMAC_MAPS.iter().map(|m| m.name.to_string()).collect();
    maps.sort();
    assert_eq!(names, maps);
}

#[test]
fn observation_and_state_sizes_are_smacs() {
    // (map, obs, state, actions): starcraft2.py's size formulas with its default options;
    // 8m's and 3s_vs_4z's (and 3s5z's state) are also quoted from SMAC's get_env_info in
    // public code.
    let expected = [
        ("3m", 30, 48, 9),
        ("8m", 80, 168, 14),
        ("25m", 250, 950, 31),
        ("5m_vs_6m", 55, 98, 12),
        ("8m_vs_9m", 85, 179, 15),
        ("10m_vs_11m", 105, 243, 17),
        ("27m_vs_30m", 285, 1170, 36),
        ("2s3z", 80, 120, 11),
        ("3s5z", 128, 216, 14),
        ("3s_vs_3z", 36, 54, 9),
        ("3s_vs_4z", 42, 61, 10),
        ("3s_vs_5z", 48, 68, 11),
        ("6h_vs_8z", 78, 140, 14),
        ("2m_vs_1z", 16, 26, 7),
    ];
    assert_eq!(expected.len(), SMAC_MAPS.len());
    for (name, obs, state, actions) in expected {
        let env = env(name, 0);
        assert_eq!(
            (env.obs_size(), env.state_size(), env.n_actions()),
            (obs, state, actions)
        );
        assert_eq!(env.obs().len(), obs * env.n_agents());
        assert_eq!(env.state().len(), state);
    }
}

#[test]
fn availability_follows_smacs_rules() {
    let env = env("3m", 1);
    for agent in 0..3 {
        let avail = env.avail_agent_actions(agent);
        // Alive: no no-op, stop always; the armies start 14 apart, beyond the shoot range.
        assert!(!avail[0] && avail[1]);
        assert!(avail[6..].iter().all(|a| !a), "agent {agent}: {avail:?}");
    }
    // The observation's move features are the move availabilities.
    let obs = env.obs();
    for agent in 0..3 {
        let avail = env.avail_agent_actions(agent);
        let moves: Vec<bool> = obs[agent * 30..agent * 30 + 4]
            .iter()
            .map(|x| *x == 1.0)
            .collect();
        assert_eq!(moves, avail[2..6]);
        // Own health, the last feature, is full.
        assert_eq!(obs[agent * 30 + 29], 1.0);
    }
}

#[test]
fn bad_actions_are_rejected_naming_agent_and_action_and_change_nothing() {
    let mut env = env("3m", 2);
    let state = env.state();
    assert_eq!(
        env.step(&[1, 1]).unwrap_err(),
        SmacActionError::WrongCount {
            given: 2,
            agents: 3
        }
    );
    let error = env.step(&[1, 9, 1]).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("agent 1: action 9 does not exist"),
        "{error}"
    );
    let error = env.step(&[1, 1, 0]).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("agent 2 cannot perform action 0"),
        "{error}"
    );
    assert!(matches!(
        env.step(&[6, 1, 1]),
        Err(SmacActionError::Unavailable {
            agent: 0,
            action: 6,
            ..
        })
    ));
    assert_eq!(env.state(), state);
    assert_eq!(env.episode_steps(), 0);
}

/// Every living agent stops (the dead no-op, as SMAC requires).
fn stop(env: &SmacEnv) -> Vec<usize> {
    (0..env.n_agents())
        .map(|a| if env.avail_agent_actions(a)[0] { 0 } else { 1 })
        .collect()
}

#[test]
fn agents_that_only_stop_lose_and_earn_nothing() {
    let mut env = env("3m", 3);
    let (total, last) = play(&mut env, &mut stop);
    // Passive agents never fire: the enemy kills them all, and the positive-only reward
    // counts nothing.
    assert_eq!(
        (total, last.battle_won, last.dead_allies, last.dead_enemies),
        (0.0, false, 3, 0)
    );
    assert_eq!(env.stats().battles_game, 1);
    assert!(matches!(
        env.step(&[0, 0, 0]),
        Err(SmacActionError::EpisodeOver)
    ));
}

/// Each agent attacks the available enemy of least health, else holds (stop): the enemy
/// comes to them, its units one after another into the focused fire.
fn focus_fire(env: &SmacEnv) -> Vec<usize> {
    let state = env.state();
    let (agents, enemies) = (env.n_agents(), env.n_enemies());
    let health = |j: usize| state[agents * 4 + j * 3];
    (0..agents)
        .map(|agent| {
            let avail = env.avail_agent_actions(agent);
            if avail[0] {
                return 0;
            }
            (0..enemies)
                .filter(|j| avail[6 + j])
                .min_by(|a, b| health(*a).total_cmp(&health(*b)))
                .map_or(1, |j| 6 + j)
        })
        .collect()
}

#[test]
fn focus_fire_kills_and_a_won_battle_pays_the_full_scaled_reward() {
    // On 3m as it is, the script trades with the built-in opponent's own focus fire.
    let mut kills = 0;
    for seed in 0..3 {
        let (total, last) = play(&mut env("3m", seed), &mut focus_fire);
        assert!(total > 0.0, "seed {seed}");
        kills += last.dead_enemies;
    }
    assert!(kills >= 3, "{kills} kills in 3 episodes");
    // Against weaker enemies it wins: every enemy's life, kill bonus and the win, which
    // max_reward scales to reward_scale_rate (20).
    let map = SmacMap::named("3m").unwrap();
    let mut scenario = map.scenario();
    scenario.enemy.unit.hp = 20.0;
    let mut env = SmacEnv::with_scenario(map, scenario.clone(), 0, SmacOptions::default()).unwrap();
    env.reset();
    let (total, last) = play(&mut env, &mut focus_fire);
    assert!(last.battle_won && last.dead_enemies == 3);
    assert!((total - 20.0).abs() < 1e-3, "{total}");
    assert_eq!((env.stats().battles_won, env.stats().win_rate()), (1, 1.0));
    // Beside the passive agents' lost battle, the envs' statistics sum as one env's.
    let mut passive =
        SmacEnv::with_scenario(map, scenario.clone(), 0, SmacOptions::default()).unwrap();
    passive.reset();
    play(&mut passive, &mut stop);
    let both: SmacStats = [env.stats(), passive.stats()].into_iter().sum();
    assert_eq!(
        (both.battles_won, both.battles_game, both.win_rate()),
        (1, 2, 0.5)
    );
    // A scenario with other armies is not this map.
    let mut other = scenario;
    other.player.count = skirmish::scenario::Count::Fixed(4);
    let error = SmacEnv::with_scenario(map, other, 0, SmacOptions::default())
        .err()
        .unwrap();
    assert!(error.contains("3 agents and 3 enemies"), "{error}");
}

#[test]
fn options_that_cannot_be_played_are_rejected_naming_the_option() {
    assert_eq!(SmacOptions::default().check(), Ok(()));
    let with = |change: fn(&mut SmacOptions)| {
        let mut options = SmacOptions::default();
        change(&mut options);
        options.check().unwrap_err()
    };
    for (error, option) in [
        (with(|o| o.step_mul = 0), "step_mul 0"),
        (with(|o| o.step_mul = 10_001), "step_mul 10001"),
        (with(|o| o.move_amount = 0.0), "move_amount 0"),
        (with(|o| o.move_amount = f32::NAN), "move_amount NaN"),
    ] {
        assert!(error.starts_with(option), "{error}");
    }
}

#[test]
fn the_same_seed_plays_the_same_episodes() {
    let trace = |seed: u64| {
        let mut env = env("8m", seed);
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let mut out = Vec::new();
        for _ in 0..2 {
            let (total, last) = play(&mut env, &mut |env| random_actions(env, &mut rng));
            out.push((
                total.to_bits(),
                last.dead_allies,
                last.dead_enemies,
                env.episode_steps(),
            ));
            env.reset();
        }
        (out, env.state())
    };
    assert_eq!(trace(4), trace(4));
    assert_ne!(trace(4).0, trace(5).0);
}

#[test]
fn random_agents_end_every_map_within_its_limit() {
    let mut rng = Pcg64Mcg::seed_from_u64(6);
    for map in &SMAC_MAPS {
        let mut env = SmacEnv::new(map, 6, SmacOptions::default());
        env.reset();
        let (total, _) = play(&mut env, &mut |env| random_actions(env, &mut rng));
        assert!(env.episode_steps() <= map.episode_limit, "{}", map.name);
        assert!(
            (0.0..=20.0 + 1e-3).contains(&total),
            "{}: {total}",
            map.name
        );
    }
}

#[test]
fn mixed_maps_number_stalkers_first_and_set_smacs_type_bits() {
    let env = env("2s3z", 0);
    let obs = env.obs();
    let state = env.state();
    // Own features (health, shield, 2 type bits) end each agent's observation: agents 0-1
    // are Stalkers ([1, 0]), 2-4 Zealots ([0, 1]).
    for agent in 0..5 {
        let own = &obs[agent * 80 + 76..agent * 80 + 80];
        let stalker = agent < 2;
        assert_eq!(
            own,
            [
                1.0,
                1.0,
                f32::from(u8::from(stalker)),
                f32::from(u8::from(!stalker))
            ]
        );
        // The state's ally rows (7 columns) end in the same bits.
        let row = &state[agent * 7..agent * 7 + 7];
        assert_eq!(
            row[5..],
            [f32::from(u8::from(stalker)), f32::from(u8::from(!stalker))]
        );
    }
    // Enemy rows (6 columns): SMAC's enemy bits count from the Zealot, so the Stalkers the
    // map creates first are [0, 1].
    let enemies = &state[35..65];
    assert_eq!(enemies[4..6], [0.0, 1.0]);
    assert_eq!(enemies[4 * 6 + 4..4 * 6 + 6], [1.0, 0.0]);
}

#[test]
fn two_marines_start_apart_and_the_zealot_charges_a_point_drawn_between_them() {
    use skirmish::sim::{Order, Side, Simulation};
    let scenario = SmacMap::named("2m_vs_1z").unwrap().scenario();
    let mut sim = Simulation::new(scenario, 9);
    let mut goals = Vec::new();
    for _ in 0..20 {
        sim.reset();
        sim.advance(1);
        let units = sim.units();
        let marines: Vec<_> = units.iter().filter(|u| u.side == Side::Player).collect();
        // gf_Spawn: one Marine at each of SMAC's (13, 12) and (19, 12), the Zealot at (16, 19).
        assert_eq!(marines.len(), 2);
        assert!((marines[0].position - bevy::math::Vec2::new(7.0, 6.0)).length() < 0.2);
        assert!((marines[1].position - bevy::math::Vec2::new(13.0, 6.0)).length() < 0.2);
        let zealot = units.iter().find(|u| u.side == Side::Enemy).unwrap();
        let Order::AttackMove(goal) = zealot.order else {
            panic!("the Zealot should attack-move, not {:?}", zealot.order);
        };
        assert!((7.0..=13.0).contains(&goal.x) && goal.y == 6.0, "{goal}");
        goals.push(goal.x);
    }
    // A new point every episode, spread over the segment.
    let (lo, hi) = goals
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), x| (lo.min(*x), hi.max(*x)));
    assert!(lo < 8.5 && hi > 11.5, "{goals:?}");
}
