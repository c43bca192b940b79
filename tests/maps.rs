//! The reference maps' game: spawn boxes, the opening order, the game-time limit, the
//! camera, SC2's within-loop attack order and weapon damage points, and the on-damage
//! reward; each checked on real layouts, battles and steps.

mod common;

use bevy::math::Vec2;
use common::{empty_field, scenario, unit};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use skirmish::env::{Action, Camera, Env, FunctionId};
use skirmish::scenario::{Mechanic, RewardFormula, Scenario, SpawnBox, UnitTypes};
use skirmish::sim::spawn::{layout, place};
use skirmish::sim::*;

fn boxes(s: &Scenario) -> [SpawnBox; 2] {
    s.spawn.boxes.expect("the shipped scenarios spawn in boxes")
}

fn run(sim: &mut Simulation, loops: u32) {
    for _ in 0..loops {
        assert_eq!(sim.advance(1), EpisodeStatus::Running);
    }
}

#[test]
fn layouts_scatter_over_the_boxes_with_the_enemy_reflected_unit_by_unit() {
    let s = scenario("8m");
    let [left, right] = boxes(&s);
    let r = s.player.unit.radius;
    let mut rng = Pcg64Mcg::seed_from_u64(2026);
    let (mut left_seen, mut right_seen, mut moved) = (0, 0, 0);
    for _ in 0..10_000 {
        let l = layout(&s, &mut rng);
        assert_eq!((l.player.len(), l.enemy.len()), (8, 8));
        let (own, other) = if l.player_on_left {
            left_seen += 1;
            (left, right)
        } else {
            right_seen += 1;
            (right, left)
        };
        assert_eq!(l.player_spawn_centre, own.centre());
        for (p, e) in l.player.iter().zip(&l.enemy) {
            // Inside the box; a unit SC2 moved off another may stand up to a diameter out.
            assert!(grown(own, 2.0 * r).contains(*p), "{p} outside {own:?}");
            moved += usize::from(!own.contains(*p));
            // The enemy's unit i is the point reflection of the player's unit i.
            let reflected = own.centre() + other.centre() - *p;
            assert!(reflected.distance(*e) < 1e-4, "{e} is not {reflected}");
        }
        let all: Vec<Vec2> = l.player.iter().chain(&l.enemy).copied().collect();
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert!(a.distance(*b) >= 2.0 * r - 1e-4, "{a} and {b} overlap");
            }
        }
    }
    assert!(
        left_seen > 4_500 && right_seen > 4_500,
        "{left_seen} / {right_seen}"
    );
    // Placement moves a unit out of the box only now and then.
    assert!(moved < 10_000, "{moved} units outside their box");
}

fn grown(b: SpawnBox, by: f32) -> SpawnBox {
    SpawnBox {
        min: (Vec2::from(b.min) - by).into(),
        max: (Vec2::from(b.max) + by).into(),
    }
}

#[test]
fn a_unit_created_on_another_goes_to_the_nearest_free_spot() {
    let map = Vec2::new(22.0, 16.0);
    let here = Vec2::new(5.0, 5.0);
    let placed = [(here, 0.375)];
    let p = place(&placed, here + Vec2::new(0.1, 0.0), 0.375, map);
    assert!((p.distance(here) - 0.75).abs() < 0.1, "{p}");
    assert!(p.x > here.x, "moved away from the unit in the way: {p}");
    // A free spot stays; a spot off the map is brought onto it.
    assert_eq!(
        place(&placed, Vec2::new(9.0, 9.0), 0.375, map),
        Vec2::new(9.0, 9.0)
    );
    assert_eq!(
        place(&[], Vec2::new(0.5, 0.1), 0.625, map),
        Vec2::new(0.625, 0.625)
    );
}

#[test]
fn the_enemy_attack_moves_to_the_centre_of_the_players_box() {
    let mut sim = Simulation::new(scenario("8m"), 3);
    let [left, right] = boxes(sim.scenario());
    for _ in 0..50 {
        let goal = sim.episode().player_spawn_centre;
        assert!(goal == left.centre() || goal == right.centre());
        let enemy: Vec<UnitState> = sim
            .units()
            .into_iter()
            .filter(|u| u.side == Side::Enemy)
            .collect();
        // A scatter over a 6 x 12 box is wider than SC2's 6 x 6 formation box: every unit
        // heads for the point itself.
        let (lo, hi) = enemy.iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), u| {
            (lo.min(u.position - u.radius), hi.max(u.position + u.radius))
        });
        if (hi - lo).max_element() > FORMATION_BOX {
            for u in &enemy {
                assert_eq!(u.order, Order::AttackMove(goal));
            }
        }
        sim.reset();
    }
}

#[test]
fn an_idle_episode_never_outlasts_the_maps_timer() {
    let s = scenario("8m");
    // TimerStart(45.0, c_timeGame): 45 game seconds of 16 loops.
    assert_eq!(s.time_limit_loops(), 720);
    assert_eq!(
        s.clone()
            .with_mechanics(s.mechanics.without(Mechanic::GameTime))
            .time_limit_loops(),
        1008
    );
    let mut sim = Simulation::new(s, 4);
    for _ in 0..30 {
        while sim.advance(64) == EpisodeStatus::Running {}
        assert!(
            sim.episode().game_loop <= 720,
            "{}",
            sim.episode().game_loop
        );
        sim.reset();
    }
}

#[test]
fn the_camera_sits_three_south_of_the_centre() {
    let s = scenario("8m");
    let camera = Camera::of(&s);
    assert_eq!(camera.centre, Vec2::new(11.0, 5.0));
    assert_eq!(camera.world_to_pixel(Vec2::new(11.0, 5.0)), (42, 42));
    // The 24-wide screen shows 1 unit beyond the north edge and 7 beyond the south one.
    assert_eq!(camera.world_to_pixel(Vec2::new(0.0, 16.0)), (3, 3));
    assert_eq!(camera.world_to_pixel(Vec2::new(22.0, 0.0)).1, 59);
    let centred = Camera::of(
        &s.clone()
            .with_mechanics(s.mechanics.without(Mechanic::CameraOffset)),
    );
    assert_eq!(centred.centre, Vec2::new(11.0, 8.0));
    // A click goes where the screen shows: the pixel of a unit is that unit.
    let mut env = Env::new(s, 1);
    let first = env.reset();
    let unit = &first.observation.units[0];
    let (x, y) = env.camera().world_to_pixel(unit.position);
    assert_eq!(
        first.observation.pixels().unit_at(x as usize, y as usize),
        Some(0)
    );
}

#[test]
fn preselect_variants_start_with_the_army_selected() {
    for (name, preselected) in [("8m", false), ("8m_preselect", true)] {
        let mut env = Env::new(scenario(name), 0);
        let first = env.reset();
        let own = first
            .observation
            .units
            .iter()
            .filter(|u| u.side == Side::Player);
        assert!(own.clone().count() == 8 && own.clone().all(|u| u.selected == preselected));
        let can_attack = first
            .observation
            .available_actions
            .contains(&FunctionId::AttackScreen);
        assert_eq!(can_attack, preselected, "{name}");
    }
}

/// Two units of `kind` attacking one enemy of the same kind at `target_at`, hurt by
/// `wound` (a closure on its health and shields), on `field`; the damage events the target
/// took in the first `loops` game loops (it fires back: its own are left out).
fn two_on_one(
    field: &str,
    seed: u64,
    kind: &str,
    target_at: Vec2,
    wound: impl Fn(&mut Health, &mut Shields),
    loops: u32,
) -> Vec<DamageEvent> {
    let mut sim = empty_field(field, seed);
    let kind = unit(kind);
    let shooters =
        [Vec2::new(8.0, 7.0), Vec2::new(8.0, 9.0)].map(|p| sim.spawn_unit(&kind, Side::Player, p));
    let target = sim.spawn_unit(&kind, Side::Enemy, target_at);
    sim.spawn_unit(&kind, Side::Enemy, Vec2::new(21.0, 15.0));
    let mut health = *sim.world().get::<Health>(target).unwrap();
    let mut shields = *sim.world().get::<Shields>(target).unwrap();
    wound(&mut health, &mut shields);
    sim.world_mut().entity_mut(target).insert((health, shields));
    for shooter in shooters {
        sim.order(shooter, Order::AttackUnit(target)).unwrap();
    }
    run(&mut sim, loops);
    let mut events = Vec::new();
    sim.take_damage_events(&mut events);
    events.retain(|e| e.victim_side == Side::Enemy);
    events
}

#[test]
fn a_marine_does_not_fire_at_a_target_killed_earlier_in_the_loop() {
    for seed in 0..20 {
        // Both attacks start in loop 0 and strike in loop 1: one kills, the other holds fire.
        let events = two_on_one(
            "8m",
            seed,
            "Marine",
            Vec2::new(12.0, 8.0),
            |h, _| h.current = 5.0,
            2,
        );
        assert_eq!(events.len(), 1, "seed {seed}: {events:?}");
        assert_eq!((events[0].life_before, events[0].life_after), (5.0, 0.0));
    }
}

#[test]
fn an_attack_ordered_away_before_its_damage_point_deals_nothing() {
    let zergling = unit("Zergling");
    assert_eq!(zergling.weapon.damage_point_loops(), 3); // 0.167 game seconds
    // The bite starts in loop 0 and lands in loop 3, unless the order of loop 3 says otherwise.
    for (away_after, hit) in [(3, false), (4, true)] {
        let mut sim = empty_field("8z", 1);
        let biter = sim.spawn_unit(&zergling, Side::Player, Vec2::new(8.0, 8.0));
        let target = sim.spawn_unit(&zergling, Side::Enemy, Vec2::new(8.8, 8.0));
        // A target that stays put and does not bite back (Move ignores enemies).
        sim.world_mut().get_mut::<Speed>(target).unwrap().0 = 1e-4;
        sim.order(target, Order::Move(Vec2::new(20.0, 8.0)))
            .unwrap();
        sim.order(biter, Order::AttackUnit(target)).unwrap();
        run(&mut sim, away_after);
        sim.order(biter, Order::Move(Vec2::new(2.0, 8.0))).unwrap();
        run(&mut sim, 2);
        let health = sim
            .units()
            .iter()
            .find(|u| u.entity == target)
            .unwrap()
            .health;
        assert_eq!(
            health.current < health.max,
            hit,
            "ordered away after {away_after} loops"
        );
    }
}

#[test]
fn missiles_launched_in_one_loop_all_land() {
    // Two Stalkers fire at a Stalker one volley from death: both missiles land (overkill).
    for seed in 0..10 {
        let wound = |h: &mut Health, s: &mut Shields| {
            s.current = 0.0;
            h.current = 10.0;
        };
        let events = two_on_one("8s", seed, "Stalker", Vec2::new(13.0, 8.0), wound, 4);
        assert_eq!(events.len(), 2, "seed {seed}: {events:?}");
    }
}

/// An env on an empty 8z field: a Zergling of each side where given, the enemy's wounded
/// to 20 life; with this reward formula.
fn zerglings(formula: RewardFormula, player: Vec2, enemy: Vec2, enemy_regen: bool) -> Env {
    let mut s = scenario("8z");
    s.reward.formula = formula;
    let mut sim = common::empty_field_of(s, 0);
    let zergling = unit("Zergling");
    let mut wounded = zergling.clone();
    if !enemy_regen {
        wounded.health_regen_per_s = 0.0;
    }
    sim.spawn_unit(&zergling, Side::Player, player);
    let victim = sim.spawn_unit(&wounded, Side::Enemy, enemy);
    sim.world_mut().get_mut::<Health>(victim).unwrap().current = 20.0;
    // It stays put and does not bite back: Move ignores enemies.
    sim.world_mut().get_mut::<Speed>(victim).unwrap().0 = 1e-4;
    sim.order(victim, Order::Move(Vec2::new(21.0, 1.0)))
        .unwrap();
    let mut env = Env::from_simulation(sim);
    env.reset();
    env
}

#[test]
fn the_on_damage_reward_counts_life_lost_to_hits_and_not_regeneration() {
    assert_eq!(scenario("8z").reward.formula, RewardFormula::Ltd2OnDamage);
    // Far apart: the wounded enemy regenerates, which the maps' trigger never sees.
    let (far, away) = (Vec2::new(2.0, 8.0), Vec2::new(20.0, 8.0));
    let mut env = zerglings(RewardFormula::Ltd2OnDamage, far, away, true);
    assert_eq!(env.step(&Action::no_op()).unwrap().reward, 0.0);
    let mut env = zerglings(RewardFormula::Ltd2Health, far, away, true);
    assert!(
        env.step(&Action::no_op()).unwrap().reward < 0.0,
        "the state's value sees it"
    );
    // Side by side: one bite of 5 in the first step (the next is 11 loops later).
    let mut env = zerglings(
        RewardFormula::Ltd2OnDamage,
        Vec2::new(8.0, 8.0),
        Vec2::new(8.8, 8.0),
        false,
    );
    let reward = env.step(&Action::no_op()).unwrap().reward;
    let expected = (20f32.sqrt() - 15f32.sqrt()) / 35f32.sqrt();
    assert!((reward - expected).abs() < 1e-5, "{reward} vs {expected}");
}

#[test]
fn bad_new_fields_are_named_with_their_line() {
    let types = UnitTypes::shipped();
    let text = std::fs::read_to_string("scenarios/8m.toml").unwrap();
    let cases = [
        (
            "min = [0.5, 2]",
            "min = [-0.5, 2]",
            "spawn.boxes",
            "on the 22 x 16 map",
        ),
        (
            "max = [21.5, 14]",
            "max = [21.5, 17]",
            "spawn.boxes",
            "on the 22 x 16 map",
        ),
        (
            "time_limit_game_s = 45",
            "time_limit_game_s = -1",
            "time_limit_game_s",
            "must be",
        ),
        (
            "time_limit_game_s = 45",
            "time_limit_s = 45",
            "time_limit_s",
            "time_limit_game_s",
        ),
        (
            "attack_move_to = \"player_spawn_centre\"",
            "attack_move_to = \"the middle\"",
            "opening.attack_move_to",
            "player_spawn_centre",
        ),
        (
            "camera_offset = [0, -3]",
            "camera_offset = [0, nan]",
            "camera_offset",
            "finite",
        ),
    ];
    for (find, replace, field, message) in cases {
        assert!(text.contains(find), "{find}");
        let bad = text.replacen(find, replace, 1);
        let line = bad.lines().position(|l| l.contains(replace)).unwrap() + 1;
        let err = Scenario::parse("8m.toml", &bad, &types).expect_err(replace);
        assert_eq!((err.line, err.field.as_str()), (line, field), "{err}");
        assert!(err.message.contains(message), "{err}");
    }

    let units = std::fs::read_to_string("assets/units.toml").unwrap();
    for (replace, message) in [
        ("damage_point_game_s = -0.05", "at least 0"),
        ("damage_point_game_s = 2", "shorter than the cooldown"),
    ] {
        let bad = units.replacen("damage_point_game_s = 0.05", replace, 1);
        let line = bad.lines().position(|l| l.contains(replace)).unwrap() + 1;
        let err = UnitTypes::parse("units.toml", &bad).expect_err(replace);
        assert_eq!(
            (err.line, err.field.as_str()),
            (line, "weapon.damage_point_game_s"),
            "{err}"
        );
        assert!(err.message.contains(message), "{err}");
    }
}
