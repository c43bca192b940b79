//! `SmacEnv`: one SMAC env, SMAC's `StarCraft2Env` calls one for one.

use std::sync::Mutex;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::smac::SmacEnv;

use super::{PySmacOptions, avail_rows, info, map_named, stats_dict};
use crate::error::{Error, Result, guarded, locked};

#[pyclass(name = "SmacEnv", module = "skirmish._native")]
pub struct PySmacEnv {
    env: Mutex<SmacEnv>,
}

#[pymethods]
impl PySmacEnv {
    #[new]
    #[pyo3(signature = (map_name, seed=0, options=None))]
    fn new(
        py: Python<'_>,
        map_name: &str,
        seed: u64,
        options: Option<PySmacOptions>,
    ) -> Result<Self> {
        guarded(|| {
            let map = map_named(map_name)?;
            let options = PySmacOptions::or_default(options);
            let env = py.detach(|| SmacEnv::new(map, seed, options));
            Ok(Self {
                env: Mutex::new(env),
            })
        })
    }

    fn reset(&self, py: Python<'_>) -> Result<()> {
        guarded(|| {
            let mut guard = locked(&self.env)?;
            let env = &mut *guard;
            py.detach(|| env.reset());
            Ok(())
        })
    }

    /// (reward, terminated, info), as SMAC's `step`.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: Vec<usize>,
    ) -> Result<(f64, bool, Bound<'py, PyDict>)> {
        guarded(|| {
            let mut guard = locked(&self.env)?;
            let env = &mut *guard;
            let step = py.detach(|| env.step(&actions))?;
            let continuing = env.options().continuing_episode;
            Ok((
                f64::from(step.reward),
                step.terminated,
                info(py, &step, continuing)?,
            ))
        })
    }

    /// Every agent's observation, one row each.
    fn obs<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f32>>> {
        guarded(|| {
            let env = locked(&self.env)?;
            let (agents, size) = (env.n_agents(), env.obs_size());
            Ok(PyArray1::from_vec(py, env.obs()).reshape([agents, size])?)
        })
    }

    fn obs_agent<'py>(&self, py: Python<'py>, agent: usize) -> Result<Bound<'py, PyArray1<f32>>> {
        guarded(|| {
            let env = locked(&self.env)?;
            if agent >= env.n_agents() {
                return Err(Error::value(format!(
                    "agent {agent} does not exist (agents are 0 to {})",
                    env.n_agents() - 1
                )));
            }
            let mut row = vec![0.0; env.obs_size()];
            env.write_obs_agent(agent, &mut row);
            Ok(PyArray1::from_vec(py, row))
        })
    }

    fn state<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray1<f32>>> {
        guarded(|| Ok(PyArray1::from_vec(py, locked(&self.env)?.state())))
    }

    /// 1 where agent i (row) may take action j (column) now.
    fn avail_actions<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<u8>>> {
        guarded(|| {
            let env = locked(&self.env)?;
            let mut out = vec![0u8; env.n_agents() * env.n_actions()];
            avail_rows(&env, &mut out);
            let array = PyArray1::from_vec(py, out);
            Ok(array.reshape([env.n_agents(), env.n_actions()])?)
        })
    }

    fn stats<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        guarded(|| stats_dict(py, locked(&self.env)?.stats()))
    }

    /// (n_agents, n_enemies, n_actions, obs_size, state_size, episode_limit).
    fn sizes(&self) -> Result<(usize, usize, usize, usize, usize, u32)> {
        guarded(|| {
            let env = locked(&self.env)?;
            Ok((
                env.n_agents(),
                env.n_enemies(),
                env.n_actions(),
                env.obs_size(),
                env.state_size(),
                env.episode_limit(),
            ))
        })
    }

    /// Whether the agents' and the enemy's units have shields (SMAC's shield bits).
    fn shield_bits(&self) -> Result<(bool, bool)> {
        guarded(|| {
            let map = locked(&self.env)?.map();
            Ok((map.shield_bits_ally() > 0, map.shield_bits_enemy() > 0))
        })
    }

    #[getter]
    fn episode_steps(&self) -> Result<u32> {
        guarded(|| Ok(locked(&self.env)?.episode_steps()))
    }
}
