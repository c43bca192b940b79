//! `Env`: one environment (`skirmish.SkirmishEnv` wraps it), and the library's lists of
//! functions and feature layers.

use std::sync::Mutex;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::env::{Action, Env, FunctionId, Layer, TimeStep, env_seed};

use crate::convert::{self, action_mask};
use crate::error::{Error, Result, guarded, locked};
use crate::scenario::PyScenario;

/// What a step returns, as Gymnasium's `step` does: (observation, reward, terminated,
/// truncated, info).
pub type PyStep<'py> = (Bound<'py, PyDict>, f64, bool, bool, Bound<'py, PyDict>);

/// The action, or with `replace_invalid` no_op and the reason, checked against `env`.
pub fn checked(
    parsed: Result<Action>,
    env: &Env,
    replace_invalid: bool,
) -> Result<(Action, Option<String>)> {
    let checked = parsed.and_then(|action| {
        env.check_action(&action)?;
        Ok(action)
    });
    match checked {
        Ok(action) => Ok((action, None)),
        Err(Error::Value(message)) if replace_invalid => Ok((Action::no_op(), Some(message))),
        Err(error) => Err(error),
    }
}

/// `info` of a step: the function mask; on the last step the outcome; the reason when an
/// invalid action was replaced by no_op.
pub fn step_info<'py>(
    py: Python<'py>,
    step: &TimeStep,
    invalid: Option<String>,
) -> Result<Bound<'py, PyDict>> {
    let info = PyDict::new(py);
    info.set_item(
        "action_mask",
        numpy::PyArray1::from_slice(py, &action_mask(&step.observation)),
    )?;
    if let Some(outcome) = step.outcome {
        info.set_item("outcome", outcome.name())?;
    }
    if let Some(message) = invalid {
        info.set_item("invalid_action", message)?;
    }
    Ok(info)
}

#[pyclass(name = "Env", module = "skirmish._native")]
pub struct PyEnv {
    env: Mutex<Env>,
    screen_size: usize,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (scenario, seed=0))]
    fn new(py: Python<'_>, scenario: &PyScenario, seed: u64) -> Result<Self> {
        guarded(|| {
            let s = scenario.scenario.clone();
            let screen_size = s.screen_size as usize;
            let env = py.detach(|| Env::new(s, seed));
            Ok(Self {
                env: Mutex::new(env),
                screen_size,
            })
        })
    }

    /// Starts an episode, as a fresh env of `seed` would when given, else the next one:
    /// (observation, info).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> Result<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        guarded(|| {
            let mut guard = locked(&self.env)?;
            let env: &mut Env = &mut guard;
            let step = py.detach(|| match seed {
                Some(seed) => env.reset_seeded(seed),
                None => env.reset(),
            });
            Ok((
                convert::observation(py, &step.observation)?,
                step_info(py, &step, None)?,
            ))
        })
    }

    /// Applies the action (PySC2 function id and points) and plays `step_mul` loops.
    /// An invalid action raises and changes nothing, or with `replace_invalid` plays
    /// no_op, the reason in `info["invalid_action"]`. After a last step it starts the
    /// next episode instead.
    #[pyo3(signature = (function, screen=None, screen2=None, replace_invalid=false))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        function: i64,
        screen: Option<(i64, i64)>,
        screen2: Option<(i64, i64)>,
        replace_invalid: bool,
    ) -> Result<PyStep<'py>> {
        guarded(|| {
            let mut guard = locked(&self.env)?;
            let env: &mut Env = &mut guard;
            let parsed = convert::action(function, screen, screen2, self.screen_size);
            let (action, invalid) = checked(parsed, env, replace_invalid)?;
            let step = py.detach(|| env.step(&action))?;
            Ok((
                convert::observation(py, &step.observation)?,
                f64::from(step.reward),
                step.terminated(),
                step.truncated(),
                step_info(py, &step, invalid)?,
            ))
        })
    }
}

/// PySC2's functions as this environment offers them, in the order of the
/// available-actions mask: (id, name, screen points, PySC2's name).
#[pyfunction]
pub fn functions() -> Vec<(u16, &'static str, usize, &'static str)> {
    FunctionId::ALL
        .iter()
        .map(|f| (f.id(), f.name(), f.points(), f.pysc2_name()))
        .collect()
}

/// The feature layers' names (PySC2's), in `feature_screen` order.
#[pyfunction]
pub fn layers() -> Vec<&'static str> {
    Layer::ALL.iter().map(|l| l.name()).collect()
}

/// The seed of env `index` of a `VecEnv` seeded `seed`.
#[pyfunction(name = "env_seed")]
pub fn py_env_seed(seed: u64, index: u64) -> u64 {
    env_seed(seed, index)
}
