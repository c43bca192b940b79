//! `SmacEnv` and `SmacVecEnv`: SMAC's multi-agent interface (`skirmish.smac` wraps them
//! in SMAC's `StarCraft2Env` and PettingZoo's `ParallelEnv`). The GIL is released while
//! environments step. This module holds what both share: the options, the map lookup,
//! `info`, `get_stats()` and the availability rows.

mod env;
mod vec_env;

pub use env::PySmacEnv;
pub use vec_env::PySmacVecEnv;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::smac::{
    SMAC_MAPS, SmacActionError, SmacEnv, SmacMap, SmacOptions, SmacStats, SmacStep,
};

use crate::error::{Error, Result};

impl From<SmacActionError> for Error {
    fn from(error: SmacActionError) -> Self {
        Error::value(error)
    }
}

/// The names of SMAC's maps shipped here.
#[pyfunction]
pub fn smac_maps() -> Vec<&'static str> {
    SMAC_MAPS.iter().map(|m| m.name).collect()
}

/// `StarCraft2Env`'s keyword arguments the simulator honours, SMAC's defaults.
#[pyclass(name = "SmacOptions", module = "skirmish._native", from_py_object)]
#[derive(Clone)]
pub struct PySmacOptions(SmacOptions);

impl PySmacOptions {
    /// The options given, else SMAC's defaults.
    fn or_default(options: Option<Self>) -> SmacOptions {
        options.map_or_else(SmacOptions::default, |o| o.0)
    }
}

#[pymethods]
impl PySmacOptions {
    #[new]
    #[pyo3(signature = (*, step_mul=8, move_amount=2.0, continuing_episode=false,
        obs_all_health=true, obs_own_health=true, obs_last_action=false,
        obs_instead_of_state=false, state_last_action=true, state_timestep_number=false,
        reward_sparse=false, reward_only_positive=true, reward_death_value=10.0,
        reward_win=200.0, reward_defeat=0.0, reward_negative_scale=0.5, reward_scale=true,
        reward_scale_rate=20.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        step_mul: u32,
        move_amount: f32,
        continuing_episode: bool,
        obs_all_health: bool,
        obs_own_health: bool,
        obs_last_action: bool,
        obs_instead_of_state: bool,
        state_last_action: bool,
        state_timestep_number: bool,
        reward_sparse: bool,
        reward_only_positive: bool,
        reward_death_value: f32,
        reward_win: f32,
        reward_defeat: f32,
        reward_negative_scale: f32,
        reward_scale: bool,
        reward_scale_rate: f32,
    ) -> Result<Self> {
        let options = SmacOptions {
            step_mul,
            move_amount,
            continuing_episode,
            obs_all_health,
            obs_own_health,
            obs_last_action,
            obs_instead_of_state,
            state_last_action,
            state_timestep_number,
            reward_sparse,
            reward_only_positive,
            reward_death_value,
            reward_win,
            reward_defeat,
            reward_negative_scale,
            reward_scale,
            reward_scale_rate,
        };
        options.check().map_err(Error::value)?;
        Ok(Self(options))
    }
}

fn map_named(name: &str) -> Result<&'static SmacMap> {
    SmacMap::named(name).map_err(Error::value)
}

/// SMAC's `info`: battle_won, dead_allies, dead_enemies, and episode_limit where SMAC
/// gives it (with `continuing_episode`).
fn info<'py>(py: Python<'py>, step: &SmacStep, continuing: bool) -> Result<Bound<'py, PyDict>> {
    let info = PyDict::new(py);
    info.set_item("battle_won", step.battle_won)?;
    info.set_item("dead_allies", step.dead_allies)?;
    info.set_item("dead_enemies", step.dead_enemies)?;
    if continuing && step.episode_limit {
        info.set_item("episode_limit", true)?;
    }
    Ok(info)
}

/// `get_stats()`: SMAC's keys, `battles_draw` the timeouts, no restarts (there are none).
fn stats_dict(py: Python<'_>, stats: SmacStats) -> Result<Bound<'_, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("battles_won", stats.battles_won)?;
    dict.set_item("battles_game", stats.battles_game)?;
    dict.set_item("battles_draw", stats.timeouts)?;
    dict.set_item("win_rate", stats.win_rate())?;
    dict.set_item("timeouts", stats.timeouts)?;
    dict.set_item("restarts", 0)?;
    Ok(dict)
}

/// Agent i's availability in row i of `out`, 1 where it may take action j.
fn avail_rows(env: &SmacEnv, out: &mut [u8]) {
    let n_actions = env.n_actions();
    for (agent, row) in out.chunks_mut(n_actions).enumerate() {
        for (cell, avail) in row.iter_mut().zip(env.avail_agent_actions(agent)) {
            *cell = u8::from(avail);
        }
    }
}

/// `skirmish bench smac` in this process: env steps/s of `threads` envs, random actions.
#[pyfunction]
#[pyo3(signature = (map_name, seconds=3.0, threads=1))]
pub fn bench_smac(py: Python<'_>, map_name: &str, seconds: f64, threads: usize) -> Result<f64> {
    let map = map_named(map_name)?;
    Ok(py.detach(|| skirmish::bench::bench_smac(map, seconds, threads.max(1)).env_steps_per_s))
}
