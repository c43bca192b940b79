//! `VecEnv`: N environments stepped on a thread pool of their own, the GIL released
//! (`skirmish.VecEnv` wraps it). Env i is seeded `env_seed(seed, i)`.

use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::env::{Env, Layer, Observation, TimeStep, VecEnv, env_seed};

use crate::convert::{self, Screens};
use crate::env::checked;
use crate::error::{Error, Result, guarded, locked};
use crate::scenario::PyScenario;

#[pyclass(name = "VecEnv", module = "skirmish._native")]
pub struct PyVecEnv {
    envs: Mutex<VecEnv>,
    screen_size: usize,
    screens: Screens,
}

/// What a batch step returns, as Gymnasium's vector `step` does: (observations,
/// rewards, terminated, truncated, info).
type PyBatchStep<'py> = (
    Bound<'py, PyDict>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
);

impl PyVecEnv {
    /// Cells of one env's `feature_screen`.
    fn cells(&self) -> usize {
        Layer::ALL.len() * self.screen_size * self.screen_size
    }

    /// Runs `work` on every env on its pool, each task also writing the bytes of the
    /// observation it returns into its env's rows of one stacked buffer, so that the
    /// screens are copied once, in parallel. Returns the results and the buffer.
    fn step_all<R: Send>(
        &self,
        envs: &mut VecEnv,
        work: impl Fn(usize, &mut Env) -> (R, Arc<Observation>) + Sync,
    ) -> (Vec<(R, Arc<Observation>)>, Vec<u8>) {
        let mut screen = self.screens.take();
        let rows: Vec<Mutex<&mut [u8]>> = screen.chunks_mut(self.cells()).map(Mutex::new).collect();
        let results = envs.run(|i, env| {
            let (result, observation) = work(i, env);
            // Each task locks its own row only: never contended.
            let mut row = rows[i].lock().unwrap_or_else(|e| e.into_inner());
            observation.write_feature_bytes(&mut row);
            (result, observation)
        });
        drop(rows);
        (results, screen)
    }

    fn batch<'py>(
        &self,
        py: Python<'py>,
        observations: &[&Observation],
        screen: Vec<u8>,
    ) -> Result<Bound<'py, PyDict>> {
        let s = self.screen_size;
        let shape = [observations.len(), Layer::ALL.len(), s, s];
        convert::batch(py, observations, self.screens.array(py, screen, shape)?)
    }
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (scenario, num_envs, seed=0, threads=1))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        num_envs: usize,
        seed: u64,
        threads: usize,
    ) -> Result<Self> {
        guarded(|| {
            if num_envs == 0 {
                return Err(Error::value("num_envs must be at least 1"));
            }
            if threads == 0 {
                return Err(Error::value("threads must be at least 1"));
            }
            let s = &scenario.scenario;
            let screen_size = s.screen_size as usize;
            let envs = py.detach(|| VecEnv::new(s, num_envs, seed, threads));
            let cells = Layer::ALL.len() * screen_size * screen_size;
            Ok(Self {
                envs: Mutex::new(envs),
                screen_size,
                screens: Screens::new(num_envs * cells),
            })
        })
    }

    fn __len__(&self) -> Result<usize> {
        Ok(locked(&self.envs)?.len())
    }

    /// Starts an episode in every env (env i as a fresh env of `env_seed(seed, i)` when
    /// `seed` is given): (observations, info).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> Result<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        guarded(|| {
            let mut guard = locked(&self.envs)?;
            let envs: &mut VecEnv = &mut guard;
            let (steps, screen) = py.detach(|| {
                self.step_all(envs, |i, env| {
                    let step = match seed {
                        Some(seed) => env.reset_seeded(env_seed(seed, i as u64)),
                        None => env.reset(),
                    };
                    ((), step.observation)
                })
            });
            let observations: Vec<&Observation> = steps.iter().map(|(_, o)| &**o).collect();
            let info = PyDict::new(py);
            info.set_item("action_mask", convert::action_masks(py, &observations)?)?;
            Ok((self.batch(py, &observations, screen)?, info))
        })
    }

    /// Steps env i with row i of `actions` (`int64`, `(N, 5)`: function index in
    /// `functions()`, x, y, x2, y2). Every action is checked first: an invalid one raises, naming its env, and no
    /// env steps; with `replace_invalid` it becomes no_op, the reason in
    /// `info["invalid_action"][i]`. An env whose episode ends is reset at once
    /// (Gymnasium's same-step autoreset): its last observation is in
    /// `info["final_obs"][i]`, its outcome in `info["outcome"][i]`.
    #[pyo3(signature = (actions, replace_invalid=false))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, i64>,
        replace_invalid: bool,
    ) -> Result<PyBatchStep<'py>> {
        guarded(|| {
            let mut guard = locked(&self.envs)?;
            let envs: &mut VecEnv = &mut guard;
            let n = envs.len();
            let shape = actions.shape();
            if shape != [n, 5] {
                return Err(Error::value(format!(
                    "actions must have shape ({n}, 5) (function index, x, y, x2, y2), not {shape:?}"
                )));
            }
            let view = actions.as_array();
            let mut parsed = Vec::with_capacity(n);
            let mut invalid = Vec::with_capacity(n);
            for (i, row) in view.rows().into_iter().enumerate() {
                let in_env = |e| match e {
                    Error::Value(message) => Error::Value(format!("env {i}: {message}")),
                    other => other,
                };
                let row = [row[0], row[1], row[2], row[3], row[4]];
                // An index outside the action space always raises; what the env rejects
                // may be replaced.
                let function = convert::function_at(row[0]).map_err(in_env)?;
                let action = convert::action_row(function, row, self.screen_size);
                let (action, reason) =
                    checked(action, &envs.envs()[i], replace_invalid).map_err(in_env)?;
                parsed.push(action);
                invalid.push(reason);
            }
            let (results, screen) = py.detach(|| {
                self.step_all(envs, |i, env| {
                    let step = env.step(&parsed[i]).expect("checked above");
                    // Same-step autoreset: the batch shows the next episode's first step.
                    let current = if step.last() {
                        env.reset().observation
                    } else {
                        step.observation.clone()
                    };
                    (step, current)
                })
            });
            let current: Vec<&Observation> = results.iter().map(|(_, o)| &**o).collect();
            let steps: Vec<&TimeStep> = results.iter().map(|(s, _)| s).collect();
            let info = PyDict::new(py);
            info.set_item("action_mask", convert::action_masks(py, &current)?)?;
            if steps.iter().any(|s| s.last()) {
                final_info(py, &info, &steps)?;
            }
            if invalid.iter().any(Option::is_some) {
                let mask: Vec<bool> = invalid.iter().map(Option::is_some).collect();
                let reasons = invalid.iter().map(|r| r.as_deref().unwrap_or(""));
                info.set_item("invalid_action", strings(py, reasons.collect())?)?;
                info.set_item("_invalid_action", PyArray1::from_vec(py, mask))?;
            }
            Ok((
                self.batch(py, &current, screen)?,
                PyArray1::from_iter(py, steps.iter().map(|s| f64::from(s.reward))),
                PyArray1::from_iter(py, steps.iter().map(|s| s.terminated())),
                PyArray1::from_iter(py, steps.iter().map(|s| s.truncated())),
                info,
            ))
        })
    }
}

/// Gymnasium's same-step autoreset entries: `final_obs` (the last observation of each
/// env that ended, else None) and `outcome` (its name, else ""), with their masks.
fn final_info(py: Python<'_>, info: &Bound<'_, PyDict>, steps: &[&TimeStep]) -> Result<()> {
    let ended: Vec<bool> = steps.iter().map(|s| s.last()).collect();
    let mut finals = Vec::with_capacity(steps.len());
    for step in steps {
        finals.push(if step.last() {
            convert::observation(py, &step.observation)?
                .into_any()
                .unbind()
        } else {
            py.None()
        });
    }
    let outcomes: Vec<&str> = steps
        .iter()
        .map(|s| s.outcome.map_or("", |o| o.name()))
        .collect();
    info.set_item("final_obs", PyArray1::from_vec(py, finals))?;
    info.set_item("_final_obs", PyArray1::from_slice(py, &ended))?;
    info.set_item("outcome", strings(py, outcomes)?)?;
    info.set_item("_outcome", PyArray1::from_vec(py, ended))?;
    Ok(())
}

/// A numpy array of strings (dtype `<U...`), as Gymnasium's vector infos hold them.
fn strings<'py>(py: Python<'py>, values: Vec<&str>) -> Result<Bound<'py, PyAny>> {
    Ok(py.import("numpy")?.call_method1("array", (values,))?)
}
