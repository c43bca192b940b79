//! SC2's order rules in hand-built situations: group orders ("magic box"), arrival, call
//! for help, damage response, leash, Move ignoring damage, attack-move priorities.

mod common;

use bevy::math::Vec2;
use bevy::prelude::Entity;
use common::{empty_field, empty_field_of, scenario, unit, unit_state};
use skirmish::scenario::{Mechanic, Mechanics};
use skirmish::sim::*;

/// A unit that must be alive.
fn alive(sim: &mut Simulation, e: Entity) -> UnitState {
    unit_state(sim, e).expect("the unit is alive")
}

fn step(sim: &mut Simulation) {
    assert_eq!(sim.advance(1), EpisodeStatus::Running, "episode ended");
}

/// An empty field with one enemy Marine far in a corner, so that the episode runs on.
fn field() -> Simulation {
    let mut sim = empty_field("8m", 3);
    sim.spawn_unit(&unit("Marine"), Side::Enemy, Vec2::new(21.5, 15.5));
    sim
}

fn idle_everywhere(sim: &mut Simulation, units: &[Entity]) -> bool {
    units.iter().all(|&u| alive(sim, u).order == Order::Idle)
}

/// Two Marines `apart` (centre to centre) on a horizontal line, moved together to
/// `point`; returns where they stopped.
fn move_pair(apart: f32, point: Vec2) -> (Vec2, Vec2) {
    let mut sim = field();
    let marine = unit("Marine");
    let a = sim.spawn_unit(&marine, Side::Player, Vec2::new(2.0, 8.0));
    let b = sim.spawn_unit(&marine, Side::Player, Vec2::new(2.0 + apart, 8.0));
    sim.order_group(&[a, b], Order::Move(point)).unwrap();
    for _ in 0..400 {
        step(&mut sim);
        if idle_everywhere(&mut sim, &[a, b]) {
            break;
        }
    }
    assert!(idle_everywhere(&mut sim, &[a, b]), "both arrived");
    (alive(&mut sim, a).position, alive(&mut sim, b).position)
}

#[test]
fn a_compact_group_keeps_its_formation_a_spread_one_converges() {
    let far = Vec2::new(15.0, 3.0);
    // The pair's box: 5.25 + 2 radii = 6.0 wide, the largest that keeps formation.
    let (a, b) = move_pair(5.25, far);
    assert!(
        (b - a - Vec2::new(5.25, 0.0)).length() < 0.25,
        "offsets held on arrival: {a} {b}"
    );
    let centre = (a + b) / 2.0;
    assert!(
        centre.distance(far) < 0.5,
        "the group's centre went to the point: {centre}"
    );

    // 6.01 wide: each Marine heads for the point itself and they settle side by side.
    let (a, b) = move_pair(5.26, far);
    assert!(a.distance(b) < 1.2, "converged: {a} {b}");
    assert!(a.distance(far) < 1.2 && b.distance(far) < 1.2);

    // A point inside the box: all share it.
    let inside = Vec2::new(4.0, 8.2);
    let (a, b) = move_pair(5.25, inside);
    assert!(
        a.distance(b) < 1.2,
        "converged on a point inside the box: {a} {b}"
    );
}

#[test]
fn group_goals_follow_the_magic_box() {
    let pair = |apart: f32| {
        [
            (Vec2::new(2.0, 8.0), 0.375),
            (Vec2::new(2.0 + apart, 8.0), 0.375),
        ]
    };
    let target = Vec2::new(15.0, 3.0);
    assert_eq!(
        group_goals(&pair(5.25), target, true),
        vec![Vec2::new(12.375, 3.0), Vec2::new(17.625, 3.0)]
    );
    assert_eq!(group_goals(&pair(5.26), target, true), vec![target; 2]);
    assert_eq!(group_goals(&pair(5.25), target, false), vec![target; 2]);
    // Near the map's edge the offsets are clamped onto the map.
    let s = scenario("8m");
    let goals = group_goals_on_map(&pair(5.25), Vec2::new(21.0, 8.0), &s);
    assert_eq!(goals[1], Vec2::new(s.map_width - 0.375, 8.0));
}

#[test]
fn units_sent_to_one_point_settle_around_it() {
    let mut sim = field();
    let marine = unit("Marine");
    // Spread out (a 9-unit-wide line): every one goes for the same point.
    let line: Vec<Entity> = (0..8)
        .map(|i| sim.spawn_unit(&marine, Side::Player, Vec2::new(1.0 + 1.3 * i as f32, 2.0)))
        .collect();
    let point = Vec2::new(8.0, 11.0);
    sim.order_group(&line, Order::Move(point)).unwrap();
    for _ in 0..300 {
        step(&mut sim);
    }
    assert!(idle_everywhere(&mut sim, &line), "every unit stopped");
    let before: Vec<Vec2> = line.iter().map(|&u| alive(&mut sim, u).position).collect();
    for _ in 0..30 {
        step(&mut sim);
    }
    for (&u, p) in line.iter().zip(&before) {
        let now = alive(&mut sim, u).position;
        assert!(now.distance(*p) < 0.01, "still jostling: {p} -> {now}");
        assert!(now.distance(point) < 3.0, "settled around the point: {now}");
    }
}

/// A hit Marine that cannot move, an attacker beyond everyone's scan range that hits it
/// every ~14 loops, and idle allies west (edge distance `near`) and north (`far`).
struct HelpSetup {
    sim: Simulation,
    attacker: Entity,
    near: Entity,
    far: Entity,
}

fn help_setup(near: f32, far: f32, mechanics: Mechanics) -> HelpSetup {
    let mut sim = empty_field_of(scenario("8m").with_mechanics(mechanics), 5);
    let marine = unit("Marine");
    let reach = 2.0 * marine.radius;
    let mut rooted = marine.clone();
    rooted.speed = 1e-4;
    rooted.hp = 1e4;
    let victim_at = Vec2::new(8.0, 8.0);
    let victim = sim.spawn_unit(&rooted, Side::Player, victim_at);
    let near = sim.spawn_unit(
        &marine,
        Side::Player,
        victim_at - Vec2::new(near + reach, 0.0),
    );
    let far = sim.spawn_unit(
        &marine,
        Side::Player,
        victim_at + Vec2::new(0.0, far + reach),
    );
    let mut sniper = marine.clone();
    sniper.weapon.range = 6.0;
    sniper.hp = 1e4;
    let attacker = sim.spawn_unit(
        &sniper,
        Side::Enemy,
        victim_at + Vec2::new(5.9 + reach, 0.0),
    );
    sim.order(attacker, Order::AttackUnit(victim)).unwrap();
    HelpSetup {
        sim,
        attacker,
        near,
        far,
    }
}

#[test]
fn call_for_help_reaches_allies_within_four_at_most_once_per_interval() {
    let HelpSetup {
        mut sim,
        attacker,
        near,
        far,
    } = help_setup(3.9, 4.5, Mechanics::default());
    let mut loops = 0;
    while alive(&mut sim, near).target != Some(attacker) {
        step(&mut sim);
        loops += 1;
        assert!(loops < 30, "the ally at 3.9 answered the first call");
    }
    assert_eq!(
        alive(&mut sim, far).target,
        None,
        "4.5 is beyond the help radius"
    );
    // Stop the ally where it is: idle again, with nothing in its scan range.
    let here = alive(&mut sim, near).position;
    sim.order(near, Order::Move(here)).unwrap();
    step(&mut sim);
    assert_eq!(alive(&mut sim, near).target, None);
    // The next hits come ~14 loops apart; only one at least 32 loops after the first
    // call is a new call.
    let mut quiet = 1;
    while alive(&mut sim, near).target.is_none() {
        step(&mut sim);
        quiet += 1;
        assert!(quiet < 70, "a second call came");
        assert_eq!(alive(&mut sim, far).target, None);
    }
    assert!(quiet >= 31, "called again after only {quiet} loops");
    assert_eq!(alive(&mut sim, near).target, Some(attacker));

    // Switched off, only the victim answers.
    let HelpSetup { mut sim, near, .. } = help_setup(
        3.9,
        4.5,
        Mechanics::default().without(Mechanic::CallForHelp),
    );
    for _ in 0..60 {
        step(&mut sim);
        assert_eq!(alive(&mut sim, near).target, None);
    }
}

#[test]
fn a_damaged_idle_unit_goes_after_an_attacker_beyond_its_scan_range() {
    let mut sim = empty_field("8m", 5);
    let marine = unit("Marine");
    let victim = sim.spawn_unit(&marine, Side::Player, Vec2::new(6.0, 8.0));
    let mut sniper = marine.clone();
    sniper.weapon.range = 6.0;
    sniper.hp = 1e4;
    // Edge distance 5.9: beyond the Marine's scan range of 5.5.
    let attacker = sim.spawn_unit(&sniper, Side::Enemy, Vec2::new(6.0 + 6.65, 8.0));
    step(&mut sim);
    assert_eq!(
        alive(&mut sim, victim).target,
        None,
        "it does not see the attacker"
    );
    sim.order(attacker, Order::AttackUnit(victim)).unwrap();
    for _ in 0..40 {
        step(&mut sim);
    }
    assert_eq!(alive(&mut sim, victim).target, Some(attacker));
    assert!(
        alive(&mut sim, attacker).health.current < 1e4,
        "it closed in and fired back"
    );
}

#[test]
fn a_chase_ends_at_the_leash_and_the_unit_walks_back() {
    for leash in [true, false] {
        let mechanics = Mechanics {
            leash,
            ..Mechanics::default()
        };
        // A long field: SC2's leash (21 plus the chaser's diameter, from where it acquired
        // its target, measured on an SC2 client) is longer than the maps are wide.
        let mut long = scenario("8m").with_mechanics(mechanics);
        long.map_width = 60.0;
        let mut sim = empty_field_of(long, 5);
        let marine = unit("Marine");
        let home = Vec2::new(1.5, 8.0);
        let guard = sim.spawn_unit(&marine, Side::Player, home);
        // A bait a little faster than the guard: never 22 ahead (where a chase drops) before
        // the guard has run its leash.
        let mut bait = marine.clone();
        bait.speed = 3.5;
        bait.hp = 1e5;
        bait.weapon.damage = 0.0;
        let bait = sim.spawn_unit(&bait, Side::Enemy, Vec2::new(6.0, 8.0));
        step(&mut sim);
        assert_eq!(
            alive(&mut sim, guard).target,
            Some(bait),
            "acquired in scan range"
        );
        // The bait runs to the far end, 57 from where the guard acquired it.
        sim.order(bait, Order::Move(Vec2::new(58.5, 8.0))).unwrap();
        let mut gave_up = false;
        let mut farthest = 0.0f32;
        for _ in 0..400 {
            step(&mut sim);
            let g = alive(&mut sim, guard);
            gave_up |= g.order == Order::Move(home);
            farthest = farthest.max(g.position.distance(home));
        }
        let g = alive(&mut sim, guard);
        if leash {
            assert!(gave_up, "the guard gave up the chase");
            let leash = 21.0 + 2.0 * marine.radius;
            assert!(
                (leash..leash + 0.3).contains(&farthest),
                "it chased {farthest}"
            );
            assert_eq!((g.order, g.target), (Order::Idle, None));
            assert!(g.position.distance(home) < 0.5, "back home: {}", g.position);
        } else {
            assert!(!gave_up);
            assert_eq!(g.target, Some(bait), "without a leash it chases on");
            assert!(g.position.distance(home) > 30.0);
        }
    }
}

#[test]
fn a_slower_chaser_drops_its_target_once_22_apart() {
    let mechanics = Mechanics::default().without(Mechanic::Leash);
    let mut long = scenario("8m").with_mechanics(mechanics);
    long.map_width = 60.0;
    let mut sim = empty_field_of(long, 5);
    let home = Vec2::new(1.5, 8.0);
    let guard = sim.spawn_unit(&unit("Marine"), Side::Player, home);
    let mut bait = unit("Marine");
    bait.speed = 6.0;
    bait.hp = 1e5;
    bait.weapon.damage = 0.0;
    let bait = sim.spawn_unit(&bait, Side::Enemy, Vec2::new(6.0, 8.0));
    step(&mut sim);
    assert_eq!(alive(&mut sim, guard).target, Some(bait));
    sim.order(bait, Order::Move(Vec2::new(58.5, 8.0))).unwrap();
    let mut apart_at_drop = None;
    for _ in 0..300 {
        let apart = alive(&mut sim, guard)
            .position
            .distance(alive(&mut sim, bait).position);
        step(&mut sim);
        if apart_at_drop.is_none() && alive(&mut sim, guard).target.is_none() {
            apart_at_drop = Some(apart);
        }
    }
    // Dropped on a scan (every 8 loops, in which the bait gains 1.0) once beyond 22.
    let apart = apart_at_drop.expect("the chase was dropped");
    assert!(
        (CHASE_DROP..CHASE_DROP + 1.1).contains(&apart),
        "dropped {apart} apart"
    );
    // Then it walks back to where it acquired the bait.
    assert!(alive(&mut sim, guard).position.distance(home) < 0.5);
}

#[test]
fn move_ignores_damage() {
    let mut sim = empty_field("8m", 5);
    let marine = unit("Marine");
    let mut tough = marine.clone();
    tough.hp = 1e4;
    let runner = sim.spawn_unit(&tough, Side::Player, Vec2::new(2.0, 8.0));
    let shooter = sim.spawn_unit(&marine, Side::Enemy, Vec2::new(11.0, 11.0));
    let goal = Vec2::new(20.0, 8.0);
    sim.order(runner, Order::Move(goal)).unwrap();
    let mut hit = false;
    for _ in 0..150 {
        step(&mut sim);
        let r = alive(&mut sim, runner);
        hit |= r.health.current < r.health.max;
        if r.order == Order::Idle {
            break;
        }
        assert_eq!(r.target, None, "a moving unit takes no target");
    }
    let r = alive(&mut sim, runner);
    assert!(hit, "the shooter hit the runner");
    assert_eq!(r.order, Order::Idle, "it arrived");
    assert!(r.position.distance(goal) < 0.5);
    assert_eq!(
        alive(&mut sim, shooter).health.current,
        45.0,
        "it never fired back"
    );
}

#[test]
fn attack_move_prefers_a_unit_that_can_fight_back_over_a_nearer_harmless_one() {
    let mut sim = empty_field("8m", 5);
    let marine = unit("Marine");
    let mover = sim.spawn_unit(&marine, Side::Player, Vec2::new(4.0, 8.0));
    let mut harmless = marine.clone();
    harmless.weapon.damage = 0.0;
    harmless.weapon.range = 0.1;
    harmless.hp = 1e4;
    // Edge distances 2 (harmless) and 4 (armed): both within scan range.
    let near = sim.spawn_unit(&harmless, Side::Enemy, Vec2::new(6.75, 8.0));
    let armed = sim.spawn_unit(&marine, Side::Enemy, Vec2::new(4.0, 12.75));
    sim.order(mover, Order::AttackMove(Vec2::new(20.0, 8.0)))
        .unwrap();
    step(&mut sim);
    assert_eq!(alive(&mut sim, mover).target, Some(armed));
    assert_ne!(alive(&mut sim, mover).target, Some(near));
}

/// A Stalker (range 6, beyond the Marines' scan) that attacks `victim` from `at`.
fn sniper(sim: &mut Simulation, at: Vec2, victim: Entity) -> Entity {
    let mut stalker = unit("Stalker");
    stalker.hp = 1e4;
    stalker.speed = 1e-4;
    let s = sim.spawn_unit(&stalker, Side::Enemy, at);
    sim.order(s, Order::AttackUnit(victim)).unwrap();
    s
}

/// A Marine that stays put and lives long.
fn post(sim: &mut Simulation, at: Vec2) -> Entity {
    let mut marine = unit("Marine");
    marine.speed = 1e-4;
    marine.hp = 1e4;
    sim.spawn_unit(&marine, Side::Player, at)
}

#[test]
fn scans_come_every_eight_loops_on_each_units_phase() {
    for (slots, acquired_at) in [(true, 5), (false, 0)] {
        let mechanics = Mechanics {
            scan_slots: slots,
            ..Mechanics::default()
        };
        let mut sim = empty_field_of(scenario("8m").with_mechanics(mechanics), 1);
        let guard = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(8.0, 8.0));
        sim.world_mut().entity_mut(guard).insert(ScanPhase(3));
        // An enemy in scan range that never fires (Move ignores enemies).
        let enemy = post(&mut sim, Vec2::new(12.0, 8.0));
        sim.world_mut().entity_mut(enemy).insert(Side::Enemy);
        sim.order(enemy, Order::Move(Vec2::new(20.0, 8.0))).unwrap();
        let mut first = None;
        for t in 0..10 {
            step(&mut sim);
            if first.is_none() && alive(&mut sim, guard).target == Some(enemy) {
                first = Some(t);
            }
        }
        assert_eq!(first, Some(acquired_at), "scan slots {slots}");
    }
}

#[test]
fn a_second_attacker_calls_again_and_an_approaching_helper_takes_it() {
    let mut sim = empty_field("8m", 2);
    let victim = post(&mut sim, Vec2::new(10.0, 8.0));
    let helper = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(7.0, 8.0));
    let first = sniper(&mut sim, Vec2::new(16.5, 8.0), victim);
    let mut t = 0;
    while alive(&mut sim, helper).target != Some(first) {
        step(&mut sim);
        t += 1;
        assert!(t < 10, "the helper answered the first call");
    }
    // Another attacker hits the same victim within the 32-loop call period: the victim
    // calls against it too, and the helper, still walking to the first, takes it.
    let second = sniper(&mut sim, Vec2::new(10.0, 14.5), victim);
    for _ in 0..6 {
        step(&mut sim);
    }
    assert!(alive(&mut sim, victim).health.current < 1e4);
    assert_eq!(alive(&mut sim, helper).target, Some(second));
}

#[test]
fn of_two_calls_in_one_loop_a_helper_answers_the_nearer_attacker() {
    for (west, east, nearer_is_west) in [(2.6, 18.0, true), (2.0, 17.4, false)] {
        let mut sim = empty_field("8m", 4);
        let helper = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(10.0, 8.0));
        let victims = [Vec2::new(8.0, 8.0), Vec2::new(12.0, 8.0)].map(|p| post(&mut sim, p));
        let a = sniper(&mut sim, Vec2::new(west, 8.0), victims[0]);
        let b = sniper(&mut sim, Vec2::new(east, 8.0), victims[1]);
        // Both shots land in loop 3; the helper answers in loop 4.
        for _ in 0..5 {
            step(&mut sim);
        }
        let nearer = if nearer_is_west { a } else { b };
        assert_eq!(alive(&mut sim, helper).target, Some(nearer));
    }
}

#[test]
fn an_attack_moving_unit_with_nothing_to_fight_answers_a_call() {
    let mut sim = empty_field("8m", 6);
    let victim = post(&mut sim, Vec2::new(10.0, 8.0));
    let walker = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(7.0, 9.0));
    sim.order(walker, Order::AttackMove(Vec2::new(1.0, 15.0)))
        .unwrap();
    let attacker = sniper(&mut sim, Vec2::new(16.5, 8.0), victim);
    for _ in 0..5 {
        step(&mut sim);
    }
    let w = alive(&mut sim, walker);
    assert_eq!(
        (w.order, w.target),
        (Order::AttackMove(Vec2::new(1.0, 15.0)), Some(attacker))
    );
    // It keeps the chase through its next scans, though the attacker is beyond scan range.
    for _ in 0..20 {
        step(&mut sim);
    }
    assert_eq!(alive(&mut sim, walker).target, Some(attacker));
}

#[test]
fn after_its_shot_a_marine_stands_for_the_backswing_unless_ordered() {
    // 0.75 game seconds: 12 loops.
    assert_eq!(unit("Marine").weapon.backswing_loops(), 12);
    for ordered in [false, true] {
        let mut sim = empty_field("8m", 1);
        let shooter = sim.spawn_unit(&unit("Marine"), Side::Player, Vec2::new(8.0, 8.0));
        let mut runner = unit("Marine");
        runner.hp = 1e4;
        // Just inside range (edge distance 4.85): once it walks off, it is out at once.
        let target = sim.spawn_unit(&runner, Side::Enemy, Vec2::new(13.6, 8.0));
        sim.order(shooter, Order::AttackUnit(target)).unwrap();
        // The shot starts in loop 0 and lands in loop 1; then the target runs off.
        step(&mut sim);
        step(&mut sim);
        assert!(alive(&mut sim, target).health.current < 1e4);
        sim.order(target, Order::Move(Vec2::new(21.0, 8.0)))
            .unwrap();
        if ordered {
            sim.order(shooter, Order::AttackUnit(target)).unwrap();
        }
        let start = alive(&mut sim, shooter).position;
        let mut first_move = None;
        for t in 2..20 {
            step(&mut sim);
            if first_move.is_none() && alive(&mut sim, shooter).position != start {
                first_move = Some(t);
            }
        }
        // Free in loop 13 (the shot's loop 1 + 12); a new order frees it at once, and it
        // follows its target as soon as that leaves range.
        let first_move = first_move.expect("it chased");
        if ordered {
            assert!(first_move < 6, "it chased in loop {first_move}");
        } else {
            assert_eq!(first_move, 13);
        }
    }
}
