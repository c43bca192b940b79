//! Action fuzzing: seeded random and deliberately malformed actions on an environment,
//! with the simulation's and the environment's invariants checked after every step.
//!
//! Malformed actions (points off the screen, unavailable functions, missing or extra
//! points) must be rejected and change nothing; valid but odd ones (zero-size rectangles,
//! attacks on own units, clicks beyond the map) must play. After each accepted step:
//! every unit on the map, hit points and shields within [0, max], no NaN in the network
//! input or the reward, the available-actions mask consistent with the selection, and the
//! episode within its time limit.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

use crate::env::{Action, Env, FunctionId, Observation, Point};
use crate::scenario::Scenario;
use crate::sim::{Side, UnitState};

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FuzzReport {
    pub scenario: String,
    /// Actions tried, accepted and rejected together.
    pub actions: u64,
    pub rejected: u64,
    pub episodes: u64,
}

/// A broken invariant, with where it happened.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{scenario}, seed {seed}, action {index} ({action:?}): {what}")]
pub struct Violation {
    pub scenario: String,
    pub seed: u64,
    pub index: u64,
    pub action: Action,
    pub what: String,
}

/// Plays `actions` fuzzed actions on one environment of `scenario`.
impl std::fmt::Display for FuzzReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} actions ({} rejected), {} episodes: every invariant held",
            self.scenario, self.actions, self.rejected, self.episodes
        )
    }
}

/// [`fuzz`] on each scenario, `actions` split evenly over them, one scenario per task of
/// a pool of `threads`; the reports in the scenarios' order.
pub fn fuzz_all(
    scenarios: &[Scenario],
    actions: u64,
    seed: u64,
    threads: usize,
) -> anyhow::Result<Vec<FuzzReport>> {
    use rayon::prelude::*;
    let each = actions.div_ceil(scenarios.len().max(1) as u64);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let reports: Vec<Result<FuzzReport, Violation>> =
        pool.install(|| scenarios.par_iter().map(|s| fuzz(s, each, seed)).collect());
    Ok(reports.into_iter().collect::<Result<_, _>>()?)
}

pub fn fuzz(scenario: &Scenario, actions: u64, seed: u64) -> Result<FuzzReport, Violation> {
    let mut env = Env::new(scenario.clone(), seed);
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0xF022);
    let size = scenario.screen_size;
    // Agent steps an episode may take: its time limit, rounded up to whole steps.
    let max_steps = scenario.time_limit_loops().div_ceil(scenario.step_mul) as u64;
    let mut report = FuzzReport {
        scenario: scenario.name.clone(),
        ..FuzzReport::default()
    };
    let mut steps_this_episode = 0u64;
    env.reset();
    for index in 0..actions {
        let obs = env.observation().clone();
        let (action, malformed) = draw_action(&obs, size, &mut rng);
        let fail = |what: String| Violation {
            scenario: scenario.name.clone(),
            seed,
            index,
            action,
            what,
        };
        let before = (
            env.simulation().units(),
            env.simulation().episode().game_loop,
        );
        match env.step(&action) {
            Err(error) => {
                report.rejected += 1;
                if !malformed {
                    return Err(fail(format!("a valid action was rejected: {error}")));
                }
                let after = (
                    env.simulation().units(),
                    env.simulation().episode().game_loop,
                );
                if before != after {
                    return Err(fail(format!("rejected ({error}) but the state changed")));
                }
            }
            Ok(step) => {
                if malformed {
                    return Err(fail("a malformed action was accepted".into()));
                }
                if !step.reward.is_finite() {
                    return Err(fail(format!("reward {}", step.reward)));
                }
                steps_this_episode += 1;
                if steps_this_episode > max_steps {
                    return Err(fail(format!(
                        "episode still running after {max_steps} steps"
                    )));
                }
                check(&step.observation, scenario).map_err(fail)?;
                if step.last() {
                    // Started here, not by the next step (which would take any action).
                    report.episodes += 1;
                    steps_this_episode = 0;
                    env.reset();
                }
            }
        }
        report.actions += 1;
    }
    Ok(report)
}

/// A random action, and whether it is malformed (must be rejected).
fn draw_action(obs: &Observation, size: u32, rng: &mut Pcg64Mcg) -> (Action, bool) {
    let point =
        |rng: &mut Pcg64Mcg| Point::new(rng.random_range(0..size), rng.random_range(0..size));
    let any_function =
        |rng: &mut Pcg64Mcg| FunctionId::ALL[rng.random_range(0..FunctionId::ALL.len())];
    let with_points = |function: FunctionId, rng: &mut Pcg64Mcg| {
        let mut points = [None, None];
        for p in points.iter_mut().take(function.points()) {
            *p = Some(point(rng));
        }
        Action { function, points }
    };
    match rng.random_range(0..10) {
        // A valid action of a random available function.
        0..=3 => {
            let function = obs.available_actions[rng.random_range(0..obs.available_actions.len())];
            (with_points(function, rng), false)
        }
        // A zero-size rectangle, or a click on one of the player's own units.
        4 => {
            let p = point(rng);
            (Action::select_rect(p, p), false)
        }
        5 => match own_unit_pixel(obs) {
            Some(p) if obs.is_available(FunctionId::AttackScreen) => {
                (Action::attack_screen(p), false)
            }
            _ => (
                Action::select_army(),
                !obs.is_available(FunctionId::SelectArmy),
            ),
        },
        // A point off the screen.
        6 => {
            let function = [
                FunctionId::SelectRect,
                FunctionId::AttackScreen,
                FunctionId::MoveScreen,
            ][rng.random_range(0..3)];
            let mut action = with_points(function, rng);
            action.points[0] = Some(Point::new(
                size + rng.random_range(0..1000),
                rng.random_range(0..size),
            ));
            (action, true)
        }
        // A function that is not available, when there is one.
        7 => match FunctionId::ALL.iter().find(|f| !obs.is_available(**f)) {
            Some(&function) => (with_points(function, rng), true),
            None => (Action::no_op(), false),
        },
        // Missing or extra points.
        _ => {
            let function = any_function(rng);
            let mut action = with_points(function, rng);
            if function.points() == 0 {
                action.points[0] = Some(point(rng));
            } else {
                action.points[function.points() - 1] = None;
            }
            (action, true)
        }
    }
}

fn own_unit_pixel(obs: &Observation) -> Option<Point> {
    (0..obs.size * obs.size).find_map(|cell| {
        let p = Point::new((cell % obs.size) as u32, (cell / obs.size) as u32);
        obs.unit_at(p).filter(|u| u.side == Side::Player).map(|_| p)
    })
}

/// The invariants of one observation.
fn check(obs: &Observation, scenario: &Scenario) -> Result<(), String> {
    // Bodies may sink into the map's edge walls by a contact's depth.
    const SLACK: f32 = 0.05;
    for u in &obs.units {
        let UnitState {
            position: p,
            health,
            shields,
            ..
        } = u;
        if !(p.is_finite()
            && (-SLACK..=scenario.map_width + SLACK).contains(&p.x)
            && (-SLACK..=scenario.map_height + SLACK).contains(&p.y))
        {
            return Err(format!("unit {} off the map at {p}", u.entity));
        }
        if !(health.current > 0.0 && health.current <= health.max) {
            return Err(format!(
                "unit {} health {} of {}",
                u.entity, health.current, health.max
            ));
        }
        if !(0.0..=shields.max).contains(&shields.current) {
            return Err(format!(
                "unit {} shields {} of {}",
                u.entity, shields.current, shields.max
            ));
        }
    }
    if let Some(x) = obs
        .feature_tensor(&scenario.features)
        .into_iter()
        .find(|x| !x.is_finite())
    {
        return Err(format!("network input value {x}"));
    }
    let own = obs.units.iter().filter(|u| u.side == Side::Player);
    let expected = |f: FunctionId| match f {
        FunctionId::NoOp | FunctionId::SelectRect => true,
        FunctionId::SelectArmy => own.clone().next().is_some(),
        FunctionId::AttackScreen | FunctionId::MoveScreen => own.clone().any(|u| u.selected),
    };
    for f in FunctionId::ALL {
        if obs.is_available(f) != expected(f) {
            return Err(format!(
                "{} available: {}, but the selection says {}",
                f.name(),
                obs.is_available(f),
                expected(f)
            ));
        }
    }
    if obs.game_loop > scenario.time_limit_loops() {
        return Err(format!("game loop {} beyond the time limit", obs.game_loop));
    }
    Ok(())
}
