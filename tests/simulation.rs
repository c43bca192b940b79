//! Real battles with asserted outcomes: combat arithmetic, orders, the built-in opponent,
//! physics effects, episodes and determinism.

mod common;

use bevy::math::Vec2;
use common::{empty_field, scenario, unit, unit_state};
use skirmish::scenario::{Mechanic, Mechanics, UnitType};
use skirmish::sim::*;

/// An empty 22 x 16 field, no built-in opponent, a long time limit.
fn sandbox() -> Simulation {
    empty_field("8m", 7)
}

/// A unit far from everything, so that neither side is empty.
fn bystander(sim: &mut Simulation, side: Side) -> bevy::prelude::Entity {
    let p = if side == Side::Enemy {
        Vec2::new(21.0, 15.0)
    } else {
        Vec2::new(1.0, 1.0)
    };
    sim.spawn_unit(&unit("Marine"), side, p)
}

fn run(sim: &mut Simulation, loops: u32) {
    for _ in 0..loops {
        assert_eq!(
            sim.advance(1),
            EpisodeStatus::Running,
            "episode ended unexpectedly"
        );
    }
}

#[test]
fn stalker_and_marine_damage_follow_sc2_arithmetic() {
    let stalker = unit("Stalker");
    let marine = unit("Marine");
    let weapon = |u: &UnitType| Weapon::of(&u.weapon);
    // Stalker on Marine: 13, no bonus (Marines are light), armour 0.
    assert_eq!(
        damage_dealt(&weapon(&stalker), marine.attributes, 0.0, 0.0),
        (0.0, 13.0)
    );
    // Stalker on Stalker: 13 + 5 vs armoured, all into 80 shields.
    assert_eq!(
        damage_dealt(&weapon(&stalker), stalker.attributes, 80.0, 1.0),
        (18.0, 0.0)
    );
    // Marine on Stalker: shields take 6; with 2 shields left, 2 + (4 - 1 armour) = 3 health.
    assert_eq!(
        damage_dealt(&weapon(&marine), stalker.attributes, 80.0, 1.0),
        (6.0, 0.0)
    );
    assert_eq!(
        damage_dealt(&weapon(&marine), stalker.attributes, 2.0, 1.0),
        (2.0, 3.0)
    );
    assert_eq!(
        damage_dealt(&weapon(&marine), stalker.attributes, 0.0, 1.0),
        (0.0, 5.0)
    );
    // Armour never takes a hit below 0.5.
    assert_eq!(
        damage_dealt(&weapon(&marine), stalker.attributes, 0.0, 10.0),
        (0.0, 0.5)
    );

    // The same numbers in a fought exchange.
    let mut sim = sandbox();
    let s = sim.spawn_unit(&stalker, Side::Player, Vec2::new(8.0, 8.0));
    let m = sim.spawn_unit(&marine, Side::Enemy, Vec2::new(12.0, 8.0));
    sim.order(s, Order::AttackUnit(m)).unwrap();
    // Both attacks start in loop 0; the Stalker's damage point (0.167 game seconds) is 3
    // loops, the Marine's (0.05) 1: one hit each lands by loop 3.
    run(&mut sim, 4);
    let (ms, ss) = (
        unit_state(&mut sim, m).unwrap(),
        unit_state(&mut sim, s).unwrap(),
    );
    assert_eq!(ms.health.current, 45.0 - 13.0);
    assert_eq!((ss.shields.current, ss.health.current), (80.0 - 6.0, 80.0));
}

#[test]
fn a_zealot_strikes_twice_per_attack_with_armour_against_each_hit() {
    let zealot = unit("Zealot");
    let mut sim = sandbox();
    let z = sim.spawn_unit(&zealot, Side::Player, Vec2::new(8.0, 8.0));
    // A Stalker touching it (80 shields, then armour 1 against each 8-damage blade).
    let s = sim.spawn_unit(&unit("Stalker"), Side::Enemy, Vec2::new(9.125, 8.0));
    sim.order(s, Order::Idle).unwrap();
    sim.order(z, Order::AttackUnit(s)).unwrap();
    let shields = |sim: &mut Simulation| unit_state(sim, s).unwrap().shields.current;
    // Damage point 0: the first blade lands as the attack starts, the second 0.28 game
    // seconds (5 loops) later.
    run(&mut sim, 1);
    let first = 80.0 - shields(&mut sim);
    run(&mut sim, 4);
    assert_eq!(80.0 - shields(&mut sim), first);
    run(&mut sim, 1);
    assert_eq!(80.0 - shields(&mut sim), first + 8.0);
    // Per hit against health: 8 - 1 armour = 7 each, 14 an attack (16 as one hit would be 15).
    let mut sim = sandbox();
    let z = sim.spawn_unit(&zealot, Side::Player, Vec2::new(8.0, 8.0));
    let mut no_shields = unit("Stalker");
    no_shields.shields = 0.0;
    no_shields.weapon.damage = 0.01;
    let t = sim.spawn_unit(&no_shields, Side::Enemy, Vec2::new(9.125, 8.0));
    sim.order(z, Order::AttackUnit(t)).unwrap();
    run(&mut sim, 6);
    assert_eq!(unit_state(&mut sim, t).unwrap().health.current, 80.0 - 14.0);
}

#[test]
fn a_passive_unit_stands_while_hit_until_ordered_to_attack() {
    let mut sim = sandbox();
    let mut marine = unit("Marine");
    marine.passive = true;
    let p = sim.spawn_unit(&marine, Side::Player, Vec2::new(8.0, 8.0));
    let e = sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(12.0, 8.0));
    run(&mut sim, 40);
    let hit = unit_state(&mut sim, p).unwrap();
    assert!(hit.health.current < 45.0, "the enemy, not passive, attacks");
    assert_eq!(unit_state(&mut sim, e).unwrap().health.current, 45.0);
    assert_eq!((hit.order, hit.target), (Order::Idle, None));
    sim.order(p, Order::AttackUnit(e)).unwrap();
    run(&mut sim, 20);
    assert!(unit_state(&mut sim, e).unwrap().health.current < 45.0);
}

#[test]
fn range_is_edge_to_edge() {
    // Rooted: each sees the other (scan range 5.5) but cannot close in.
    let mut marine = unit("Marine");
    marine.speed = 1e-4;
    // Two Marines (radius 0.375, range 5): in range up to a centre distance of 5.75.
    for (distance, expect_fire) in [(5.74, true), (5.76, false)] {
        let mut sim = sandbox();
        let a = sim.spawn_unit(&marine, Side::Player, Vec2::new(8.0, 8.0));
        let b = sim.spawn_unit(&marine, Side::Enemy, Vec2::new(8.0 + distance, 8.0));
        run(&mut sim, 30);
        let (a, b) = (
            unit_state(&mut sim, a).unwrap(),
            unit_state(&mut sim, b).unwrap(),
        );
        assert_eq!(
            a.health.current < 45.0 && b.health.current < 45.0,
            expect_fire,
            "centre distance {distance}"
        );
    }
}

#[test]
fn cooldown_jitter_stays_within_bounds() {
    let mut sim = sandbox();
    let mut wall = unit("Marine");
    wall.hp = 1e6;
    wall.health_regen_per_s = 0.0;
    let shooter = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(8.0, 8.0));
    let target = sim.spawn_unit(&wall, Side::Player, Vec2::new(11.0, 8.0));
    bystander(&mut sim, Side::Enemy);
    sim.order(shooter, Order::AttackUnit(target)).unwrap();
    let mut last_health = 1e6;
    let mut shots = Vec::new();
    for t in 0..3000u32 {
        run(&mut sim, 1);
        let h = unit_state(&mut sim, target).unwrap().health.current;
        if h < last_health {
            shots.push(t);
        }
        last_health = h;
    }
    let intervals: Vec<u32> = shots.windows(2).map(|w| w[1] - w[0]).collect();
    let base = unit("Marine").weapon.cooldown_loops(); // 13.664
    assert!(
        intervals.iter().all(|i| (12..=16).contains(i)),
        "{intervals:?}"
    );
    let mean = intervals.iter().sum::<u32>() as f32 / intervals.len() as f32;
    // Jitter is uniform in -1..=2 loops: the mean interval is the base + 0.5.
    assert!((mean - (base + 0.5)).abs() < 0.25, "mean interval {mean}");
    let distinct: std::collections::BTreeSet<_> = intervals.iter().collect();
    assert!(distinct.len() >= 3, "no jitter: {distinct:?}");
}

#[test]
fn friends_can_be_attacked_and_shields_and_zerg_health_regenerate() {
    let mut sim = sandbox();
    let marine = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(8.0, 8.0));
    let other_marine = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(7.0, 8.0));
    let stalker = sim.spawn_unit(&unit("Stalker"), Side::Player, Vec2::new(11.0, 8.0));
    let hydra = sim.spawn_unit(&unit("Hydralisk"), Side::Player, Vec2::new(8.0, 11.0));
    bystander(&mut sim, Side::Enemy);
    sim.order(marine, Order::AttackUnit(stalker)).unwrap();
    sim.order(other_marine, Order::AttackUnit(hydra)).unwrap();
    // The attacks start in loop 0 and land at the Marines' damage point, loop 1.
    run(&mut sim, 2);
    assert_eq!(
        unit_state(&mut sim, stalker).unwrap().shields.current,
        74.0,
        "AttackUnit on a friend damages it"
    );
    // 6 damage, then already one loop of zerg regeneration.
    let hydra_health = unit_state(&mut sim, hydra).unwrap().health.current;
    assert!(
        (hydra_health - (84.0 + 0.38 / 22.4)).abs() < 1e-4,
        "{hydra_health}"
    );
    sim.order(marine, Order::Idle).unwrap();
    sim.order(other_marine, Order::Idle).unwrap();
    // The Stalker was hit in loop 1: no regeneration until 160 loops have passed.
    run(&mut sim, 159);
    assert_eq!(unit_state(&mut sim, stalker).unwrap().shields.current, 74.0);
    run(&mut sim, 40);
    let shields = unit_state(&mut sim, stalker).unwrap().shields.current;
    let expected = 74.0 + 40.0 * 2.8 / 22.4; // 2.8 per second after the delay
    assert!(
        (shields - expected).abs() < 0.2,
        "shields {shields}, expected about {expected}"
    );
    // Zerg: 0.38 hp per second, always.
    let hydra_health = unit_state(&mut sim, hydra).unwrap().health.current;
    let expected = 84.0 + 0.38 * 200.0 / 22.4;
    assert!(
        (hydra_health - expected).abs() < 0.05,
        "hydralisk {hydra_health}, expected {expected}"
    );
    // Friendly fire provokes no retaliation.
    assert_eq!(unit_state(&mut sim, stalker).unwrap().target, None);
}

/// Two Marines at 5 hp, each one shot from death, firing at each other: their attacks
/// start together and reach their damage point in the same loop.
fn duel(seed: u64, mechanics: Mechanics) -> (EpisodeStatus, usize) {
    let mut s = scenario("8m");
    s.mechanics = mechanics;
    let mut sim = common::empty_field_of(s, seed);
    let a = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(8.0, 8.0));
    let b = sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(12.0, 8.0));
    for e in [a, b] {
        sim.world_mut().get_mut::<Health>(e).unwrap().current = 5.0;
    }
    let status = sim.advance(10);
    (status, sim.units().len())
}

#[test]
fn a_loop_resolves_its_attacks_one_at_a_time_in_a_random_order() {
    // In SC2's random order, the first to strike kills the other, who then does not fire.
    let mut outcomes = std::collections::HashSet::new();
    for seed in 0..40 {
        let (status, survivors) = duel(seed, Mechanics::default());
        assert_eq!(survivors, 1, "seed {seed}: exactly one dies");
        let EpisodeStatus::Finished(outcome) = status else {
            panic!("seed {seed}: {status:?}")
        };
        outcomes.insert(outcome);
    }
    assert_eq!(
        outcomes,
        std::collections::HashSet::from([Outcome::Win, Outcome::Loss]),
        "either may strike first"
    );
    // Decided together, both die: a draw.
    let together = Mechanics::default().without(Mechanic::LoopOrder);
    assert_eq!(
        duel(0, together),
        (EpisodeStatus::Finished(Outcome::Draw), 0)
    );
}

#[test]
fn time_limit_goes_to_more_health_plus_shields() {
    for (damage, expected) in [(10.0, Outcome::Win), (0.0, Outcome::Draw)] {
        let mut s = scenario("8m");
        s.time_limit = 32; // 2 game seconds
        let mut sim = Simulation::with_options(
            s.clone(),
            1,
            SimulationOptions {
                built_in_opponent: false,
            },
        );
        sim.clear_units();
        sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(2.0, 8.0));
        let enemy = sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(20.0, 8.0));
        sim.world_mut().get_mut::<Health>(enemy).unwrap().current -= damage;
        assert_eq!(sim.advance(1000), EpisodeStatus::Finished(expected));
        assert_eq!(sim.episode().game_loop, s.time_limit_loops());
    }
}

#[test]
fn move_ignores_enemies_while_attack_move_engages() {
    for attack in [false, true] {
        let mut sim = sandbox();
        let runner = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(2.0, 4.0));
        let mut sentry_type = unit("Marine");
        // Melee reach and no minimum scan range: it will not notice the runner on its own.
        sentry_type.weapon.range = 0.1;
        sentry_type.min_scan_range = 0.0;
        sentry_type.help_radius = 0.0;
        let sentry = sim.spawn_unit(&sentry_type, Side::Enemy, Vec2::new(11.0, 8.0));
        sim.order(sentry, Order::Move(Vec2::new(11.0, 8.0)))
            .unwrap();
        let goal = Vec2::new(20.0, 4.0);
        sim.order(
            runner,
            if attack {
                Order::AttackMove(goal)
            } else {
                Order::Move(goal)
            },
        )
        .unwrap();
        for _ in 0..80 {
            sim.advance(1);
        }
        let sentry_health = unit_state(&mut sim, sentry).map_or(0.0, |u| u.health.current);
        if attack {
            assert!(
                sentry_health < 45.0,
                "attack-move engages the enemy it meets"
            );
        } else {
            assert_eq!(sentry_health, 45.0, "move never fires");
            let r = unit_state(&mut sim, runner).unwrap();
            assert!(r.position.x > 10.0, "the runner kept going: {}", r.position);
        }
    }
}

#[test]
fn idle_units_acquire_respond_and_call_for_help() {
    // Acquisition: an enemy walks into range of an idle Marine.
    let mut sim = sandbox();
    let guard = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(6.0, 8.0));
    let walker = sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(18.0, 8.0));
    sim.order(walker, Order::Move(Vec2::new(10.0, 8.0)))
        .unwrap();
    run(&mut sim, 60);
    assert_eq!(unit_state(&mut sim, guard).unwrap().target, Some(walker));
    assert!(unit_state(&mut sim, walker).unwrap().health.current < 45.0);

    // Response: a Stalker shoots from 6, beyond the Marines' acquire range of 5; the victim
    // and an ally within the help radius both go for it.
    let mut sim = sandbox();
    let victim = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(6.0, 8.0));
    let ally = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(4.0, 8.0));
    let far = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(6.0, 15.5));
    let stalker = sim.spawn_unit(&unit("Stalker"), Side::Enemy, Vec2::new(6.0 + 6.9, 8.0));
    sim.order(stalker, Order::AttackUnit(victim)).unwrap();
    // The Stalker's shot lands in loop 3 (its damage point); the Marines answer in loop 4.
    run(&mut sim, 5);
    assert!(unit_state(&mut sim, victim).unwrap().health.current < 45.0);
    assert_eq!(unit_state(&mut sim, victim).unwrap().target, Some(stalker));
    assert_eq!(unit_state(&mut sim, ally).unwrap().target, Some(stalker));
    assert_eq!(
        unit_state(&mut sim, far).unwrap().target,
        None,
        "beyond the help radius"
    );
    run(&mut sim, 30);
    assert!(
        unit_state(&mut sim, stalker).unwrap().shields.current < 80.0,
        "the Marines closed in and fired"
    );
}

#[test]
fn built_in_opponent_reaches_and_fights_the_player() {
    let mut sim = Simulation::new(scenario("8m"), 3);
    let enemies: Vec<_> = sim
        .units()
        .into_iter()
        .filter(|u| u.side == Side::Enemy)
        .collect();
    assert_eq!(enemies.len(), 8);
    assert!(
        enemies
            .iter()
            .all(|u| matches!(u.order, Order::AttackMove(_)))
    );
    let status = sim.advance(10_000);
    assert!(matches!(status, EpisodeStatus::Finished(_)));
    let survivors = sim.units();
    assert!(survivors.len() < 16, "units died");
    assert!(
        sim.episode().game_loop < sim.scenario().time_limit_loops(),
        "fought to the end before the time limit"
    );
}

#[test]
fn zerglings_surround_a_target_rather_than_stack() {
    let mut sim = sandbox();
    let mut post = unit("Marine");
    post.hp = 1e6;
    post.weapon.damage = 0.01;
    let target = sim.spawn_unit(&post, Side::Enemy, Vec2::new(14.0, 8.0));
    let zergling = unit("Zergling");
    let lings: Vec<_> = (0..10)
        .map(|i| {
            sim.spawn_unit(
                &zergling,
                Side::Player,
                Vec2::new(4.0 + 0.8 * (i % 2) as f32, 6.0 + 0.8 * (i / 2) as f32),
            )
        })
        .collect();
    for &l in &lings {
        sim.order(l, Order::AttackUnit(target)).unwrap();
    }
    run(&mut sim, 150);
    let centre = unit_state(&mut sim, target).unwrap().position;
    let states: Vec<_> = lings
        .iter()
        .map(|&l| unit_state(&mut sim, l).unwrap())
        .collect();
    let attacking: Vec<_> = states
        .iter()
        .filter(|z| {
            edge_distance(z.position, z.radius, centre, post.radius) <= zergling.weapon.range + 0.02
        })
        .collect();
    assert!(
        attacking.len() >= 5,
        "only {} of 10 Zerglings reached the target",
        attacking.len()
    );
    // They spread around it: the attackers' directions cover more than half a turn.
    let mut angles: Vec<f32> = attacking
        .iter()
        .map(|z| (z.position - centre).to_angle())
        .collect();
    angles.sort_by(f32::total_cmp);
    let largest_gap = angles
        .windows(2)
        .map(|w| w[1] - w[0])
        .chain([angles[0] + std::f32::consts::TAU - angles[angles.len() - 1]])
        .fold(0.0f32, f32::max);
    assert!(
        largest_gap < std::f32::consts::PI,
        "attackers bunched on one side: {angles:?}"
    );
    // Crowded, pressing, but nobody stands inside anybody else.
    for (i, a) in states.iter().enumerate() {
        for b in &states[i + 1..] {
            assert!(
                a.position.distance(b.position) > 0.8 * (a.radius + b.radius),
                "stacked Zerglings"
            );
        }
    }
}

fn episode_hashes(seed: u64) -> (Vec<u64>, Vec<Vec2>) {
    let mut sim = Simulation::new(scenario("32m"), seed);
    let start = sim.units().iter().map(|u| u.position).collect();
    let mut hashes = vec![sim.state_hash()];
    while sim.advance(1) == EpisodeStatus::Running {
        hashes.push(sim.state_hash());
    }
    hashes.push(sim.state_hash());
    (hashes, start)
}

#[test]
fn the_same_seed_repeats_the_trajectory_and_another_changes_the_layout() {
    let (a, start_a) = episode_hashes(11);
    let (b, start_b) = episode_hashes(11);
    assert!(a.len() > 100, "a full 32m episode");
    assert_eq!(a, b);
    let (_, start_c) = episode_hashes(12);
    assert_eq!(start_a, start_b);
    assert_ne!(start_a, start_c);
}

#[test]
fn spawn_is_symmetric_and_episodes_reset_cleanly() {
    let mut sim = Simulation::new(scenario("16s"), 5);
    let s = sim.scenario().clone();
    let mut sides_seen = std::collections::BTreeSet::new();
    for _ in 0..10 {
        let units = sim.units();
        let (player, enemy): (Vec<_>, Vec<_>) = units.iter().partition(|u| u.side == Side::Player);
        assert_eq!((player.len(), enemy.len()), (16, 16));
        // The enemy army is the player's reflected through the map centre.
        for p in &player {
            let reflected = Vec2::new(s.map_width, s.map_height) - p.position;
            assert!(enemy.iter().any(|e| reflected.distance(e.position) < 1e-4));
        }
        sides_seen.insert(sim.episode().player_on_left);
        assert!(matches!(sim.advance(100_000), EpisodeStatus::Finished(_)));
        sim.reset();
        sim.advance(1);
        // 32 units + 4 map edges: the previous episode's bodies left the physics world.
        assert_eq!(sim.physics_bodies(), sim.units().len() + 4);
        sim.reset();
    }
    assert_eq!(sides_seen.len(), 2, "the player's side is random");
}

#[test]
fn ranged_count_is_drawn_per_episode_and_equal_on_both_sides() {
    let mut sim = Simulation::new(scenario("4-32m"), 9);
    let mut sizes = std::collections::BTreeSet::new();
    for _ in 0..12 {
        let units = sim.units();
        let player = units.iter().filter(|u| u.side == Side::Player).count();
        assert_eq!(player * 2, units.len());
        assert!((4..=32).contains(&player));
        sizes.insert(player);
        sim.reset();
    }
    assert!(sizes.len() > 3, "{sizes:?}");
}

#[test]
fn a_unit_walks_right_up_to_each_map_edge() {
    // The edges are walls just outside the 22 x 16 map: a unit sent beyond one stops with
    // its side on it, however long it keeps pushing.
    for (goal, edge) in [
        (Vec2::new(11.0, -5.0), Vec2::new(11.0, 0.0)),
        (Vec2::new(11.0, 21.0), Vec2::new(11.0, 16.0)),
        (Vec2::new(-5.0, 8.0), Vec2::new(0.0, 8.0)),
        (Vec2::new(27.0, 8.0), Vec2::new(22.0, 8.0)),
    ] {
        let mut sim = sandbox();
        let marine = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(11.0, 8.0));
        bystander(&mut sim, Side::Enemy);
        sim.order(marine, Order::Move(goal)).unwrap();
        run(&mut sim, 22 * 8);
        let at = unit_state(&mut sim, marine).unwrap().position;
        let gap = at.distance(edge) - 0.375;
        assert!(gap.abs() < 0.01, "toward {goal}: {gap} from the edge");
    }
}
