//! The PySC2-shaped environment: rasterisation, actions, masks, reward, time steps,
//! feature tensors, VecEnv, scripted players and evaluation.

use std::collections::BTreeSet;

mod common;

use bevy::math::Vec2;
use common::{scenario, unit};
use skirmish::env::*;
use skirmish::eval::{EvalSpec, evaluate};
use skirmish::players::{Player, Scripted, weakest_nearest};
use skirmish::progress::Unwatched;
use skirmish::scenario::Scenario;
use skirmish::sim::*;

/// An empty 8m field (22 x 16, camera 24 wide, 84 px), no built-in opponent; `place`
/// puts units, then the environment observes them.
/// An empty 8m field with the camera on the map's centre (the golden pixels below assume
/// it), `place`d units, an env over it.
fn env_on_empty_field(place: impl FnOnce(&mut Simulation)) -> Env {
    let mut s = scenario("8m");
    s.camera_offset = [0.0, 0.0];
    let mut sim = common::empty_field_of(s, 3);
    place(&mut sim);
    let mut env = Env::from_simulation(sim);
    env.reset();
    env
}

fn pixels_of(obs: &Observation, entity: bevy::prelude::Entity) -> BTreeSet<(usize, usize)> {
    let mut out = BTreeSet::new();
    for y in 0..obs.size {
        for x in 0..obs.size {
            if obs
                .unit_at(Point::new(x as u32, y as u32))
                .is_some_and(|u| u.entity == entity)
            {
                out.insert((x, y));
            }
        }
    }
    out
}

fn square(range: std::ops::RangeInclusive<usize>) -> BTreeSet<(usize, usize)> {
    range
        .clone()
        .flat_map(|y| range.clone().map(move |x| (x, y)))
        .collect()
}

#[test]
fn units_rasterise_to_the_golden_pixels() {
    // 84 px over 24 world units: 3.5 px per unit; the map centre (11, 8) is pixel (42, 42).
    let camera = Camera {
        centre: Vec2::new(11.0, 8.0),
        width: 24.0,
        size: 84,
    };
    assert_eq!(camera.world_to_pixel(Vec2::new(11.0, 8.0)), (42, 42));
    // The y axis flips: one unit up is 3.5 rows up.
    assert_eq!(camera.world_to_pixel(Vec2::new(11.0, 9.0)), (42, 38));
    assert_eq!(camera.world_to_pixel(Vec2::new(-1.0, 20.0)), (0, 0));

    let (mut marine, mut stalker) = (None, None);
    let env = env_on_empty_field(|sim| {
        marine = Some(sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(11.0, 8.0)));
        stalker = Some(sim.spawn_unit(&unit("Stalker"), Side::Enemy, Vec2::new(5.0, 12.0)));
    });
    let obs = env.observation();
    // Marine, radius 0.375 (1.31 px): the 4 pixels whose centres are within it.
    assert_eq!(pixels_of(obs, marine.unwrap()), square(41..=42));
    // Stalker, radius 0.625 at (5, 12): centre pixel (21, 28), a 4 x 4 block.
    let block: BTreeSet<_> = (19..=22)
        .flat_map(|x| (26..=29).map(move |y| (x, y)))
        .collect();
    assert_eq!(pixels_of(obs, stalker.unwrap()), block);
    assert_eq!(obs.at(Layer::PlayerRelative, 41, 41), PLAYER_SELF);
    assert_eq!(obs.at(Layer::PlayerRelative, 20, 27), PLAYER_ENEMY);
    assert_eq!(obs.at(Layer::PlayerRelative, 30, 30), 0);
    assert_eq!(obs.at(Layer::UnitType, 20, 27), 74);
    assert_eq!(
        (
            obs.at(Layer::UnitHitPoints, 20, 27),
            obs.at(Layer::UnitShields, 20, 27)
        ),
        (80, 80)
    );
    assert_eq!(obs.at(Layer::UnitHitPointsRatio, 41, 41), 255);

    // A unit far smaller than a pixel still shows at its centre pixel.
    let mut tiny = unit("Marine");
    tiny.radius = 0.01;
    let mut t = None;
    let env = env_on_empty_field(|sim| {
        t = Some(sim.spawn_unit(&tiny, Side::Player, Vec2::new(11.0, 8.0)))
    });
    assert_eq!(pixels_of(env.observation(), t.unwrap()), square(42..=42));
}

#[test]
fn where_units_overlap_the_nearest_centre_takes_the_pixel() {
    let (mut a, mut b) = (None, None);
    let env = env_on_empty_field(|sim| {
        a = Some(sim.spawn_unit(&unit("Stalker"), Side::Player, Vec2::new(11.0, 8.0)));
        b = Some(sim.spawn_unit(&unit("Stalker"), Side::Enemy, Vec2::new(11.6, 8.0)));
    });
    let obs = env.observation();
    let (pa, pb) = (pixels_of(obs, a.unwrap()), pixels_of(obs, b.unwrap()));
    assert!(pa.is_disjoint(&pb));
    for &(x, y) in pa.iter().chain(&pb) {
        let centre = env.camera().pixel_centre(x, y);
        let nearest_a =
            centre.distance(Vec2::new(11.0, 8.0)) <= centre.distance(Vec2::new(11.6, 8.0));
        assert_eq!(pa.contains(&(x, y)), nearest_a, "pixel ({x}, {y})");
    }
}

/// A field with three own Marines in a row and one enemy Marine far off.
fn three_marines() -> (Env, Vec<bevy::prelude::Entity>, bevy::prelude::Entity) {
    let mut own = Vec::new();
    let mut enemy = None;
    let env = env_on_empty_field(|sim| {
        for x in [4.0, 6.0, 8.0] {
            own.push(sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(x, 8.0)));
        }
        enemy = Some(sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(20.0, 14.0)));
    });
    (env, own, enemy.unwrap())
}

fn pixel(env: &Env, p: Vec2) -> Point {
    let (x, y) = env.camera().world_to_pixel(p);
    Point::new(x as u32, y as u32)
}

fn order_of(env: &mut Env, unit: bevy::prelude::Entity) -> Order {
    env.simulation()
        .units()
        .into_iter()
        .find(|u| u.entity == unit)
        .unwrap()
        .order
}

fn selected(env: &mut Env, own: &[bevy::prelude::Entity]) -> Vec<bool> {
    let units = env.simulation().units();
    own.iter()
        .map(|e| units.iter().find(|u| u.entity == *e).unwrap().selected)
        .collect()
}

#[test]
fn selecting_units_changes_the_availability_mask() {
    let (mut env, own, _) = three_marines();
    let obs = env.observation().clone();
    use FunctionId::*;
    assert_eq!(obs.available_actions, vec![NoOp, SelectRect, SelectArmy]);
    assert_eq!(obs.available_mask(), vec![1.0, 1.0, 1.0, 0.0, 0.0]);
    let err = env
        .step(&Action::attack_screen(Point::new(1, 1)))
        .unwrap_err();
    assert!(
        matches!(
            err,
            ActionError::Unavailable {
                function: AttackScreen,
                ..
            }
        ),
        "{err}"
    );

    // A rectangle over the first two Marines, corners in either order.
    let (lo, hi) = (
        pixel(&env, Vec2::new(3.5, 8.5)),
        pixel(&env, Vec2::new(6.5, 7.5)),
    );
    for (a, b) in [(lo, hi), (hi, lo)] {
        let step = env.step(&Action::select_rect(a, b)).unwrap();
        assert_eq!(selected(&mut env, &own), vec![true, true, false]);
        assert!(
            step.observation.is_available(AttackScreen)
                && step.observation.is_available(MoveScreen)
        );
        assert_eq!(
            step.observation
                .at(Layer::Selected, a.x as usize, a.y as usize),
            0,
            "corner off the units"
        );
    }
    // select_army takes all; an empty rectangle deselects all (it replaces the selection).
    env.step(&Action::select_army()).unwrap();
    assert_eq!(selected(&mut env, &own), vec![true, true, true]);
    let step = env
        .step(&Action::select_rect(Point::new(0, 0), Point::new(3, 3)))
        .unwrap();
    assert_eq!(selected(&mut env, &own), vec![false, false, false]);
    assert!(!step.observation.is_available(AttackScreen));
}

#[test]
fn attack_and_move_orders_from_clicks() {
    let (mut env, own, enemy) = three_marines();
    env.step(&Action::select_rect(
        pixel(&env, Vec2::new(3.5, 8.5)),
        pixel(&env, Vec2::new(4.5, 7.5)),
    ))
    .unwrap();

    // On an enemy's pixel: attack that unit.
    let enemy_at = env
        .observation()
        .units
        .iter()
        .find(|u| u.entity == enemy)
        .unwrap()
        .position;
    env.step(&Action::attack_screen(pixel(&env, enemy_at)))
        .unwrap();
    assert_eq!(order_of(&mut env, own[0]), Order::AttackUnit(enemy));
    // On an own unit's pixel: attack the friend.
    let friend_at = env
        .observation()
        .units
        .iter()
        .find(|u| u.entity == own[2])
        .unwrap()
        .position;
    env.step(&Action::attack_screen(pixel(&env, friend_at)))
        .unwrap();
    assert_eq!(order_of(&mut env, own[0]), Order::AttackUnit(own[2]));
    // On empty ground: attack-move to that pixel's centre.
    let p = Point::new(40, 60);
    env.step(&Action::attack_screen(p)).unwrap();
    assert_eq!(
        order_of(&mut env, own[0]),
        Order::AttackMove(env.camera().pixel_centre(40, 60))
    );
    env.step(&Action::move_screen(p)).unwrap();
    assert_eq!(
        order_of(&mut env, own[0]),
        Order::Move(env.camera().pixel_centre(40, 60))
    );
    // Unselected units were not ordered.
    assert_eq!(order_of(&mut env, own[1]), Order::Idle);
    // Beyond the map's edge (the camera shows more than the map): the nearest point on it.
    env.step(&Action::move_screen(Point::new(40, 83))).unwrap();
    let Order::Move(edge) = order_of(&mut env, own[0]) else {
        panic!("a move")
    };
    assert_eq!(edge.y, unit("Marine").radius);
}

#[test]
fn orders_to_the_selection_are_group_orders() {
    let (mut env, own, enemy) = three_marines();
    // The three Marines fit in SC2's 6 x 6 box, so each keeps its offset from the group's
    // centre; on a unit, all attack that one unit.
    env.step(&Action::select_army()).unwrap();
    let goal = env.camera().pixel_centre(60, 30);
    env.step(&Action::attack_screen(Point::new(60, 30)))
        .unwrap();
    for (i, &u) in own.iter().enumerate() {
        let offset = Vec2::new(2.0 * i as f32 - 2.0, 0.0);
        let Order::AttackMove(p) = order_of(&mut env, u) else {
            panic!("an attack-move")
        };
        assert!(
            (p - goal - offset).length() < 0.2,
            "{p} vs {goal} + {offset}"
        );
    }
    env.step(&Action::attack_screen(pixel(&env, Vec2::new(20.0, 14.0))))
        .unwrap();
    for &u in &own {
        assert_eq!(order_of(&mut env, u), Order::AttackUnit(enemy));
    }
}

#[test]
fn invalid_actions_are_rejected_and_change_nothing() {
    let (mut env, _, _) = three_marines();
    env.step(&Action::select_army()).unwrap();
    let before = (env.simulation().state_hash(), env.observation().clone());
    let bad = [
        Action::attack_screen(Point::new(84, 3)),
        Action::move_screen(Point::new(3, 1000)),
        Action::select_rect(Point::new(0, 0), Point::new(90, 0)),
        Action {
            function: FunctionId::MoveScreen,
            points: [None, None],
        },
        Action {
            function: FunctionId::NoOp,
            points: [Some(Point::new(1, 1)), None],
        },
    ];
    for action in bad {
        let err = env.step(&action).expect_err("invalid");
        assert!(!err.to_string().is_empty());
        assert_eq!(
            (env.simulation().state_hash(), env.observation().clone()),
            before,
            "{err}"
        );
    }
    assert!(matches!(
        env.step(&bad[0]).unwrap_err(),
        ActionError::OffScreen {
            x: 84,
            y: 3,
            size: 84
        }
    ));
}

#[test]
fn killing_one_full_health_marine_unharmed_sums_to_one() {
    let mut target = None;
    let mut env = env_on_empty_field(|sim| {
        for y in [7.0, 9.0] {
            sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(8.0, y));
        }
        target = Some(sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(12.0, 8.0)));
        // It cannot hurt back, so no damage is taken.
        sim.world_mut()
            .get_mut::<Weapon>(target.unwrap())
            .unwrap()
            .damage = 0.0;
    });
    let mut total = 0.0;
    let mut step = env.step(&Action::select_army()).unwrap();
    total += step.reward;
    while !step.last() {
        step = env.step(&Action::no_op()).unwrap();
        total += step.reward;
        assert!(step.reward >= 0.0);
    }
    assert_eq!(step.outcome, Some(Outcome::Win));
    assert!((total - 1.0).abs() < 1e-5, "total reward {total}");
}

#[test]
fn last_step_then_a_new_episode() {
    let mut env = Env::new(scenario("4m"), 1);
    let first = env.reset();
    assert_eq!(
        (first.step_type, first.discount, first.reward),
        (StepType::First, 1.0, 0.0)
    );
    let mut player = Scripted::Awn.player(0);
    let mut step = first;
    let mut steps = 0;
    while !step.last() {
        step = env.step(&player.act(&step.observation)).unwrap();
        steps += 1;
        if !step.last() {
            assert_eq!(
                (step.step_type, step.discount, step.outcome),
                (StepType::Mid, 1.0, None)
            );
        }
    }
    assert!(steps > 3);
    assert_eq!(step.discount, 0.0);
    assert!(step.outcome.is_some());
    let next = env.step(&Action::no_op()).unwrap();
    assert_eq!(next.step_type, StepType::First);
    assert_eq!(next.observation.game_loop, 0);
    assert_eq!(
        (next.observation.own_units, next.observation.enemy_units),
        (4, 4)
    );
}

/// An environment redraws each observation into the buffers of the one before; over
/// battles (units moving, selected, hurt and dying) and episode boundaries every redrawn
/// observation equals one drawn from scratch, whether the player keeps its observations
/// (no buffer to reuse) or lets them go.
#[test]
fn redrawn_observations_equal_fresh_ones() {
    for keep in [false, true] {
        let mut env = Env::new(scenario("8m"), 4);
        let camera = *env.camera();
        let mut player = Scripted::Ra.player(2);
        let mut step = env.reset();
        let mut kept = Vec::new();
        let mut episodes = 0;
        while episodes < 2 {
            let obs = step.observation.clone();
            let pixels = PixelMap::rasterise(&camera, &obs.units);
            assert_eq!(obs.pixels(), &pixels);
            let layers = feature_layers(&pixels, &obs.units);
            assert_eq!(obs.feature_screen(), layers);
            let mut stale = vec![0xab; layers.len()];
            obs.write_feature_bytes(&mut stale);
            assert!(
                stale
                    .iter()
                    .zip(&layers)
                    .all(|(&b, &v)| b as u16 == v.min(255))
            );
            let own = obs.units.iter().filter(|u| u.side == Side::Player).count() as u32;
            assert_eq!(
                (obs.own_units, obs.enemy_units),
                (own, obs.units.len() as u32 - own)
            );
            episodes += u32::from(step.last());
            step = env.step(&player.act(&obs)).unwrap();
            if keep {
                kept.push(obs);
            }
        }
    }
}

/// Checks every pixel's channels against the layers, independently of the implementation.
fn check_tensor(obs: &Observation, s: &Scenario, expected_channels: usize) {
    let config = &s.features;
    assert_eq!(channels(config), expected_channels);
    let tensor = obs.feature_tensor(config);
    let cells = obs.size * obs.size;
    assert_eq!(tensor.len(), expected_channels * cells);
    let category = |v: u16, t: &[f32]| t.iter().filter(|x| v as f32 >= **x).count();
    let mut seen_categories = BTreeSet::new();
    for y in 0..obs.size {
        for x in 0..obs.size {
            let mut expected = vec![0.0; expected_channels];
            match obs.at(Layer::PlayerRelative, x, y) {
                0 => {}
                who => {
                    expected[if who == PLAYER_SELF { 0 } else { 1 }] = 1.0;
                    expected[2] = obs.at(Layer::Selected, x, y) as f32;
                    let hp = category(obs.at(Layer::UnitHitPoints, x, y), &config.hp_thresholds);
                    expected[3 + hp] = 1.0;
                    seen_categories.insert(hp);
                    if !config.shield_thresholds.is_empty() {
                        let base = 3 + config.hp_thresholds.len() + 1;
                        expected[base
                            + category(
                                obs.at(Layer::UnitShields, x, y),
                                &config.shield_thresholds,
                            )] = 1.0;
                    }
                }
            }
            let got: Vec<f32> = (0..expected_channels)
                .map(|c| tensor[c * cells + y * obs.size + x])
                .collect();
            assert_eq!(got, expected, "pixel ({x}, {y})");
        }
    }
    assert!(
        seen_categories.len() >= 2,
        "the situation exercises several hp categories"
    );
    // The compact form round-trips to the same tensor.
    assert_eq!(obs.compact(config).to_tensor(config), tensor);
}

#[test]
fn feature_tensor_matches_the_layers() {
    for (name, unit_name, expected_channels) in [("8m", "Marine", 6), ("8s", "Stalker", 11)] {
        let s = scenario(name);
        let mut sim = Simulation::with_options(
            s.clone(),
            4,
            SimulationOptions {
                built_in_opponent: false,
            },
        );
        sim.clear_units();
        let u = unit(unit_name);
        let a = sim.spawn_unit(&u, Side::Player, Vec2::new(6.0, 8.0));
        let b = sim.spawn_unit(&u, Side::Enemy, Vec2::new(15.0, 8.0));
        sim.spawn_unit(&u, Side::Enemy, Vec2::new(15.0, 12.0));
        sim.set_selected(a, true).unwrap();
        {
            let world = sim.world_mut();
            world.get_mut::<Health>(b).unwrap().current = 10.0;
            world.get_mut::<Shields>(b).unwrap().current = u.shields / 2.0;
        }
        let env = Env::from_simulation(sim);
        check_tensor(env.observation(), &s, expected_channels);
    }
}

fn trajectory(threads: usize) -> Vec<(u32, i64, u32)> {
    let s = scenario("8m");
    let mut envs = VecEnv::new(&s, 3, 42, threads);
    let mut players: Vec<Box<dyn Player>> = (0..3).map(|i| Scripted::Ra.player(i)).collect();
    let mut steps = envs.reset();
    let mut out = Vec::new();
    for _ in 0..120 {
        let actions: Vec<Action> = players
            .iter_mut()
            .zip(&steps)
            .map(|(p, s)| p.act(&s.observation))
            .collect();
        steps = envs
            .step(&actions)
            .into_iter()
            .map(Result::unwrap)
            .collect();
        out.extend(steps.iter().map(|s| {
            (
                s.observation.game_loop,
                (s.reward * 1e6) as i64,
                s.observation.enemy_units,
            )
        }));
    }
    out
}

#[test]
fn vec_env_results_do_not_depend_on_threads() {
    let one = trajectory(1);
    assert_eq!(one, trajectory(2));
    // More threads than envs: the caller's share is empty.
    assert_eq!(one, trajectory(4));
    // The envs are seeded apart: they play different episodes.
    assert_ne!(
        one.iter().step_by(3).collect::<Vec<_>>(),
        one.iter().skip(1).step_by(3).collect::<Vec<_>>()
    );
}

#[test]
fn scripted_players_click_where_their_rules_say_in_a_hand_built_situation() {
    let (mut weak, mut strong) = (None, None);
    let mut env = env_on_empty_field(|sim| {
        sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(4.0, 8.0));
        strong = Some(sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(12.0, 8.0)));
        weak = Some(sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(16.0, 8.0)));
        sim.world_mut()
            .get_mut::<Health>(weak.unwrap())
            .unwrap()
            .current = 20.0;
    });
    let obs = env.observation().clone();
    assert_eq!(Scripted::Na.player(0).act(&obs), Action::no_op());
    // RA and AWN select the army first.
    assert_eq!(Scripted::Ra.player(0).act(&obs), Action::select_army());
    assert_eq!(Scripted::Awn.player(0).act(&obs), Action::select_army());
    // R picks available functions with in-range points: always valid.
    let mut r = Scripted::R.player(9);
    let mut functions = BTreeSet::new();
    for _ in 0..200 {
        let action = r.act(&obs);
        env.check_action(&action).unwrap();
        functions.insert(action.function);
    }
    assert_eq!(functions.len(), 3, "{functions:?}");

    let step = env.step(&Action::select_army()).unwrap();
    let obs = step.observation.clone();
    // AWN: the weaker enemy, though it is farther.
    let awn = Scripted::Awn.player(0).act(&obs);
    let Action {
        function: FunctionId::AttackScreen,
        points: [Some(p), None],
    } = awn
    else {
        panic!("{awn:?}")
    };
    assert_eq!(obs.unit_at(p).map(|u| u.entity), weak);
    assert_eq!(weakest_nearest(&obs), Some(p));
    // RA: attack_screen at random pixels all over the screen.
    let mut ra = Scripted::Ra.player(1);
    let points: BTreeSet<_> = (0..50)
        .map(|_| match ra.act(&obs) {
            Action {
                function: FunctionId::AttackScreen,
                points: [Some(p), None],
            } => p,
            other => panic!("{other:?}"),
        })
        .collect();
    assert!(points.len() > 40);
    let _ = strong;
}

#[test]
fn evaluation_is_deterministic_whatever_the_threads() {
    let s = scenario("4m");
    let run = |threads| {
        let spec = EvalSpec {
            episodes: 40,
            seed: 7,
            threads,
        };
        evaluate(
            &s,
            "RA",
            &|seed| Scripted::Ra.player(seed),
            spec,
            &Unwatched,
            None,
        )
        .unwrap()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one.wins + one.draws + one.losses, 40);
    assert!((one.score - (one.wins as f64 + one.draws as f64 / 2.0) / 40.0).abs() < 1e-12);
}

#[test]
fn evaluations_count_the_attack_clicks_that_land_on_an_enemy() {
    let s = scenario("4m");
    let row = |player: Scripted| {
        let spec = EvalSpec {
            episodes: 8,
            seed: 3,
            threads: 1,
        };
        evaluate(
            &s,
            player.name(),
            &|seed| player.player(seed),
            spec,
            &Unwatched,
            None,
        )
        .unwrap()
    };
    let (na, ra, awn) = (row(Scripted::Na), row(Scripted::Ra), row(Scripted::Awn));
    assert_eq!((na.attack_clicks, na.attack_on_enemy()), (0, None));
    // AWN clicks enemy pixels only; RA's uniformly random pixels rarely show one.
    assert!(awn.attack_clicks > 8 * 10);
    assert_eq!(awn.attack_on_enemy(), Some(1.0));
    assert!(ra.attack_clicks > 8 * 10);
    assert!(ra.attack_on_enemy().unwrap() < 0.1, "{ra:?}");
}

#[test]
fn every_reward_formula_values_one_kill_at_one() {
    use skirmish::scenario::RewardFormula::*;
    for (formula, win_bonus) in [
        (Ltd2, 0.0),
        (Ltd, 0.0),
        (Ltd2Health, 0.0),
        (WinLoss, 0.0),
        (Ltd2, 0.5),
    ] {
        let mut s = scenario("8s");
        s.time_limit = 20_000;
        s.reward.formula = formula;
        s.reward.win_bonus = win_bonus;
        let mut sim = Simulation::with_options(
            s,
            3,
            SimulationOptions {
                built_in_opponent: false,
            },
        );
        sim.clear_units();
        for y in [7.0, 9.0] {
            sim.spawn_unit(&unit("Stalker"), Side::Player, Vec2::new(8.0, y));
        }
        let target = sim.spawn_unit(&unit("Stalker"), Side::Enemy, Vec2::new(13.0, 8.0));
        // It cannot hurt back (no damage, no bonus), so no damage is taken.
        let mut weapon = sim.world_mut().get_mut::<Weapon>(target).unwrap();
        (weapon.damage, weapon.bonus) = (0.0, None);
        let mut env = Env::from_simulation(sim);
        let mut step = env.reset();
        let mut rewards = Vec::new();
        while !step.last() {
            step = env.step(&Action::no_op()).unwrap();
            rewards.push(step.reward);
        }
        let total: f32 = rewards.iter().sum();
        assert!(
            (total - (1.0 + win_bonus)).abs() < 1e-4,
            "{formula:?}: total {total}"
        );
        if formula == WinLoss {
            assert!(rewards[..rewards.len() - 1].iter().all(|r| *r == 0.0));
        }
    }
}

/// A resumed training run restores each env's episode in flight in a new env: from the
/// random stream's state at the episode's start and the actions taken since. That new
/// env must play the episode exactly as the original, which had other episodes before it.
#[test]
fn an_episode_replays_exactly_in_a_new_env_from_its_start_rng() {
    for (name, _) in skirmish::scenario::SHIPPED_SCENARIOS {
        let mut s = scenario(name);
        s.screen_size = 16;
        let mut original = Env::new(s.clone(), 11);
        let mut player = Scripted::R.player(5);
        let mut observation = original.reset().observation;
        let mut actions = Vec::new();
        // Two whole episodes, then part of a third.
        let mut finished = 0;
        while finished < 2 || actions.len() < 7 {
            let action = player.act(&observation);
            let step = original.step(&action).unwrap();
            actions.push(action);
            observation = step.observation.clone();
            if step.last() {
                finished += 1;
                actions.clear();
                observation = original.reset().observation;
            }
        }
        let mut restored = Env::new(s.clone(), 999);
        let first = restored.reset_from(original.episode_rng().clone());
        assert_eq!(first.step_type, StepType::First);
        let features = &s.features;
        // Both continue from the same point with the same actions: every step must agree.
        let mut restored_obs = first.observation;
        for action in &actions {
            restored_obs = restored.step(action).unwrap().observation;
        }
        assert_eq!(
            restored_obs.compact(features).codes,
            observation.compact(features).codes,
            "{name}: the restored episode differs"
        );
        // The rest of the episode and two more: the next episodes' layouts come from the
        // same random stream, and nothing else may carry over either.
        let mut ended = 0;
        for k in 0.. {
            let action = player.act(&observation);
            let a = original.step(&action).unwrap();
            let b = restored.step(&action).unwrap();
            assert_eq!(a.reward, b.reward, "{name}: step {k} after the restore");
            assert_eq!(a.outcome, b.outcome, "{name}: step {k} after the restore");
            assert_eq!(
                a.observation.compact(features).codes,
                b.observation.compact(features).codes,
                "{name}: step {k} after the restore"
            );
            observation = a.observation.clone();
            if a.last() {
                ended += 1;
                if ended == 3 {
                    break;
                }
                observation = original.reset().observation;
                let b = restored.reset().observation;
                assert_eq!(
                    observation.compact(features).codes,
                    b.compact(features).codes,
                    "{name}: episode {ended} after the restore"
                );
            }
        }
    }
}

/// The observations (as bytes), rewards and step types of `player` playing `env` for
/// `steps` steps from `first`.
fn play(
    env: &mut Env,
    first: TimeStep,
    player: &mut dyn Player,
    steps: usize,
) -> Vec<(Vec<u8>, f32, StepType)> {
    let mut step = first;
    let mut out = vec![(
        step.observation.feature_bytes(),
        step.reward,
        step.step_type,
    )];
    for _ in 0..steps {
        step = env.step(&player.act(&step.observation)).unwrap();
        out.push((
            step.observation.feature_bytes(),
            step.reward,
            step.step_type,
        ));
    }
    out
}

#[test]
fn reset_seeded_plays_as_a_fresh_env_of_that_seed() {
    let mut fresh = Env::new(scenario("8m"), 11);
    let first = fresh.reset();
    let expected = play(&mut fresh, first, Scripted::Ra.player(5).as_mut(), 40);
    // Another seed, an episode half played, then the reset with seed 11.
    let mut env = Env::new(scenario("8m"), 3);
    let first = env.reset();
    let other = play(&mut env, first, Scripted::Ra.player(1).as_mut(), 25);
    assert_ne!(other[1..], expected[1..26]);
    let first = env.reset_seeded(11);
    assert_eq!(
        play(&mut env, first, Scripted::Ra.player(5).as_mut(), 40),
        expected
    );
}

#[test]
fn truncation_is_the_time_limit_with_both_sides_standing() {
    // Two Marines out of each other's reach, 10 game seconds: the time limit ends the episode.
    let mut s = scenario("8m");
    s.time_limit = 160;
    let options = SimulationOptions {
        built_in_opponent: false,
    };
    let mut sim = Simulation::with_options(s, 0, options);
    sim.clear_units();
    sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(2.0, 8.0));
    sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(20.0, 8.0));
    let mut env = Env::from_simulation(sim);
    env.reset();
    let mut step = env.step(&Action::no_op()).unwrap();
    while !step.last() {
        assert!(!step.truncated() && !step.terminated());
        step = env.step(&Action::no_op()).unwrap();
    }
    assert!(step.truncated() && !step.terminated(), "{:?}", step.outcome);
    assert_eq!(step.outcome, Some(Outcome::Draw));
    // A battle fought to the end: terminated.
    let mut env = Env::new(scenario("4m"), 1);
    let mut step = env.reset();
    let mut awn = Scripted::Awn.player(0);
    while !step.last() {
        step = env.step(&awn.act(&step.observation)).unwrap();
    }
    assert!(step.terminated() && !step.truncated());
    assert!(step.observation.own_units == 0 || step.observation.enemy_units == 0);
}

#[test]
fn feature_bytes_are_the_layers_and_players_act_on_layers_alone() {
    let mut env = Env::new(scenario("4s"), 2);
    let mut step = env.reset();
    let mut awn = Scripted::Awn.player(0);
    for _ in 0..30 {
        let obs = step.observation.clone();
        let bytes = obs.feature_bytes();
        assert_eq!(bytes.len(), obs.feature_screen().len());
        assert!(
            bytes
                .iter()
                .zip(obs.feature_screen())
                .all(|(&b, &v)| u16::from(b) == v)
        );
        // Written into a stale buffer (a recycled batch row), every byte is rewritten.
        let mut stale = vec![0xab; bytes.len()];
        obs.write_feature_bytes(&mut stale);
        assert_eq!(stale, bytes);
        // Stalkers carry shields: the layer is not empty.
        assert!(obs.layer(Layer::UnitShields).iter().any(|&v| v > 0));
        let rebuilt = Observation::from_layers(
            obs.size,
            obs.feature_screen().to_vec(),
            obs.available_actions.clone(),
            obs.game_loop,
            obs.own_units,
            obs.enemy_units,
        );
        assert_eq!(rebuilt.unit_at(Point::new(0, 0)), None);
        assert_eq!(rebuilt.feature_bytes(), bytes);
        let mut stale = vec![0xab; bytes.len()];
        rebuilt.write_feature_bytes(&mut stale);
        assert_eq!(stale, bytes);
        for kind in Scripted::ALL {
            assert_eq!(
                kind.player(4).act(&rebuilt),
                kind.player(4).act(&obs),
                "{kind:?}"
            );
        }
        step = env.step(&awn.act(&obs)).unwrap();
    }
}
