//! `evaluate` (`eval`'s score rows) and `bench_env`, in this process.

use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::eval::EvalSpec;
use skirmish::players::{Player, Scripted};
use skirmish::progress::Unwatched;

use crate::error::{Error, Result, guarded, locked};
use crate::players::CallablePlayer;
use crate::scenario::PyScenario;

/// `eval`'s score row for a scripted player (by name) or a Python callable, with the
/// command line's seeds: dict(scenario, player, episodes, wins, draws, losses, score).
#[pyfunction]
#[pyo3(signature = (player, scenario, episodes, seed=0, threads=1, name=None))]
pub fn evaluate<'py>(
    py: Python<'py>,
    player: Bound<'py, PyAny>,
    scenario: &PyScenario,
    episodes: u32,
    seed: u64,
    threads: usize,
    name: Option<String>,
) -> Result<Bound<'py, PyDict>> {
    guarded(|| {
        if episodes == 0 {
            return Err(Error::value("episodes must be at least 1"));
        }
        let s = &scenario.scenario;
        let spec = EvalSpec {
            episodes,
            seed,
            threads: threads.max(1),
        };
        let row = if let Ok(kind) = player.extract::<String>() {
            let kind = Scripted::from_name(&kind)?;
            let make = |seed| kind.player(seed);
            py.detach(|| skirmish::eval::evaluate(s, kind.name(), &make, spec, &Unwatched, None))?
        } else {
            if !player.is_callable() {
                return Err(Error::value(
                    "player must be a scripted player's name (NA, R, RA, AWN) or a callable",
                ));
            }
            let callable = Arc::new(player.clone().unbind());
            let error = Arc::new(Mutex::new(None));
            let label = name.unwrap_or_else(|| "python".to_string());
            let make = |_seed: u64| -> Box<dyn Player> {
                Box::new(CallablePlayer {
                    callable: callable.clone(),
                    error: error.clone(),
                })
            };
            let result =
                py.detach(|| skirmish::eval::evaluate(s, &label, &make, spec, &Unwatched, None));
            if let Some(e) = locked(&error)?.take() {
                return Err(e);
            }
            result?
        };
        let out = PyDict::new(py);
        out.set_item("scenario", row.scenario)?;
        out.set_item("player", row.player)?;
        out.set_item("episodes", row.episodes)?;
        out.set_item("wins", row.wins)?;
        out.set_item("draws", row.draws)?;
        out.set_item("losses", row.losses)?;
        out.set_item("score", row.score)?;
        out.set_item("attack_clicks", row.attack_clicks)?;
        out.set_item("attack_clicks_on_enemy", row.attack_clicks_on_enemy)?;
        Ok(out)
    })
}

/// `skirmish bench env` in this process: agent steps/s of `threads` envs played by RA.
#[pyfunction]
#[pyo3(signature = (scenario, seconds=3.0, threads=1))]
pub fn bench_env(py: Python<'_>, scenario: &PyScenario, seconds: f64, threads: usize) -> f64 {
    let s = &scenario.scenario;
    py.detach(|| skirmish::bench::bench_env(s, seconds, threads.max(1), 1).agent_steps_per_s)
}
