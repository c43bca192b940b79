//! `SmacVecEnv`: N SMAC envs stepped together, batches out as numpy arrays.

use std::sync::Mutex;

use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::env::{VecEnv, env_seed};
use skirmish::smac::SmacEnv;

use super::{PySmacOptions, avail_rows, map_named, stats_dict};
use crate::error::{Error, Result, guarded, locked};

/// N SMAC envs stepped in Rust on a thread pool of their own, the GIL released; an env
/// whose episode ends starts the next at once (its `terminated` and `info` say so). Env i
/// is seeded `env_seed(seed, i)`.
#[pyclass(name = "SmacVecEnv", module = "skirmish._native")]
pub struct PySmacVecEnv {
    envs: Mutex<VecEnv<SmacEnv>>,
}

/// What reset and step return besides rewards: observations (N, agents, obs), states
/// (N, state), availability (N, agents, actions).
type Batch<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray3<u8>>,
);

impl PySmacVecEnv {
    fn batch<'py>(py: Python<'py>, envs: &VecEnv<SmacEnv>) -> Result<Batch<'py>> {
        let first = &envs.envs()[0];
        let (n, agents, actions) = (envs.len(), first.n_agents(), first.n_actions());
        let (obs_size, state_size) = (first.obs_size(), first.state_size());
        let mut obs = vec![0.0f32; n * agents * obs_size];
        let mut state = vec![0.0f32; n * state_size];
        let mut avail = vec![0u8; n * agents * actions];
        for (i, env) in envs.envs().iter().enumerate() {
            env.write_obs(&mut obs[i * agents * obs_size..(i + 1) * agents * obs_size]);
            env.write_state(&mut state[i * state_size..(i + 1) * state_size]);
            avail_rows(
                env,
                &mut avail[i * agents * actions..(i + 1) * agents * actions],
            );
        }
        Ok((
            PyArray1::from_vec(py, obs).reshape([n, agents, obs_size])?,
            PyArray1::from_vec(py, state).reshape([n, state_size])?,
            PyArray1::from_vec(py, avail).reshape([n, agents, actions])?,
        ))
    }
}

#[pymethods]
impl PySmacVecEnv {
    #[new]
    #[pyo3(signature = (map_name, num_envs, seed=0, threads=1, options=None))]
    fn new(
        py: Python<'_>,
        map_name: &str,
        num_envs: usize,
        seed: u64,
        threads: usize,
        options: Option<PySmacOptions>,
    ) -> Result<Self> {
        guarded(|| {
            let map = map_named(map_name)?;
            if num_envs == 0 || threads == 0 {
                return Err(Error::value("num_envs and threads must be at least 1"));
            }
            let options = PySmacOptions::or_default(options);
            let envs = py.detach(|| {
                let envs = (0..num_envs)
                    .map(|i| SmacEnv::new(map, env_seed(seed, i as u64), options))
                    .collect();
                VecEnv::from_envs(envs, threads)
            });
            Ok(Self {
                envs: Mutex::new(envs),
            })
        })
    }

    fn reset<'py>(&self, py: Python<'py>) -> Result<Batch<'py>> {
        guarded(|| {
            let mut guard = locked(&self.envs)?;
            let envs = &mut *guard;
            py.detach(|| envs.run(|_, env| env.reset()));
            Self::batch(py, envs)
        })
    }

    /// `actions` (N, agents): (rewards, terminated, battle_won, observations, states,
    /// availability), the last three of the next episode where one ended. Checked whole
    /// first: an error changes nothing.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, i64>,
    ) -> Result<(
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray3<f32>>,
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray3<u8>>,
    )> {
        guarded(|| {
            let mut guard = locked(&self.envs)?;
            let envs = &mut *guard;
            let (n, agents) = (envs.len(), envs.envs()[0].n_agents());
            if actions.shape() != [n, agents] {
                return Err(Error::value(format!(
                    "actions have shape {:?}: need ({n}, {agents})",
                    actions.shape()
                )));
            }
            let view = actions.as_array();
            let mut rows: Vec<Vec<usize>> = Vec::with_capacity(n);
            for (i, row) in view.rows().into_iter().enumerate() {
                let row: Vec<usize> = row
                    .iter()
                    .map(|a| {
                        usize::try_from(*a).map_err(|_| {
                            Error::value(format!("env {i}: action {a} does not exist"))
                        })
                    })
                    .collect::<Result<_>>()?;
                rows.push(row);
            }
            // Checked before any env steps (availability does not change between here and there).
            for (i, (env, row)) in envs.envs().iter().zip(&rows).enumerate() {
                env.check_actions(row)
                    .map_err(|e| Error::value(format!("env {i}: {e}")))?;
            }
            let steps = py.detach(|| {
                envs.run(|i, env| {
                    let step = env.step(&rows[i]).expect("checked above");
                    if step.terminated {
                        env.reset();
                    }
                    step
                })
            });
            let rewards: Vec<f32> = steps.iter().map(|s| s.reward).collect();
            let terminated: Vec<bool> = steps.iter().map(|s| s.terminated).collect();
            let won: Vec<bool> = steps.iter().map(|s| s.battle_won).collect();
            let (obs, state, avail) = Self::batch(py, envs)?;
            Ok((
                PyArray1::from_vec(py, rewards),
                PyArray1::from_vec(py, terminated),
                PyArray1::from_vec(py, won),
                obs,
                state,
                avail,
            ))
        })
    }

    /// `get_stats()` of all the envs together.
    fn stats<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        guarded(|| {
            stats_dict(
                py,
                locked(&self.envs)?.envs().iter().map(SmacEnv::stats).sum(),
            )
        })
    }

    fn __len__(&self) -> Result<usize> {
        guarded(|| Ok(locked(&self.envs)?.len()))
    }
}
