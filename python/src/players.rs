//! The scripted baselines from Python, and Python callables as players.

use std::sync::{Arc, Mutex};

use numpy::{PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use skirmish::env::{Action, FunctionId, Layer, Observation, Point};
use skirmish::players::{Player, Scripted};

use crate::convert;
use crate::error::{Error, Result, guarded, locked};

/// A scripted baseline (NA, R, RA, AWN) seeded as `eval` seeds it: it reads the feature
/// layers and the available actions of an observation and returns a PySC2 action.
#[pyclass(name = "ScriptedPlayer", module = "skirmish._native")]
pub struct PyScriptedPlayer {
    player: Mutex<Box<dyn Player>>,
    kind: Scripted,
}

#[pymethods]
impl PyScriptedPlayer {
    #[new]
    #[pyo3(signature = (name, seed=0))]
    fn new(name: &str, seed: u64) -> Result<Self> {
        let kind = Scripted::from_name(name)?;
        Ok(Self {
            player: Mutex::new(kind.player(seed)),
            kind,
        })
    }

    #[getter]
    fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// The action for an observation: (function id, screen or None, screen2 or None).
    fn act(
        &self,
        feature_screen: PyReadonlyArray3<'_, u8>,
        available: Vec<u8>,
    ) -> Result<(u16, Option<(u32, u32)>, Option<(u32, u32)>)> {
        guarded(|| {
            let shape = feature_screen.shape();
            if shape[0] != Layer::ALL.len() || shape[1] != shape[2] {
                return Err(Error::value(format!(
                    "feature_screen must have shape ({}, S, S), not {shape:?}",
                    Layer::ALL.len()
                )));
            }
            if available.len() != FunctionId::ALL.len() {
                return Err(Error::value(format!(
                    "available_actions must have {} entries, not {}",
                    FunctionId::ALL.len(),
                    available.len()
                )));
            }
            let layers: Vec<u16> = feature_screen
                .as_array()
                .iter()
                .map(|&b| u16::from(b))
                .collect();
            let available_actions = FunctionId::ALL
                .into_iter()
                .zip(&available)
                .filter(|(_, a)| **a != 0)
                .map(|(f, _)| f)
                .collect();
            let obs = Observation::from_layers(shape[1], layers, available_actions, 0, 0, 0);
            let action = locked(&self.player)?.act(&obs);
            let p = |i: usize| action.points[i].map(|p| (p.x, p.y));
            Ok((action.function.id(), p(0), p(1)))
        })
    }
}

/// The scripted players' names.
#[pyfunction]
pub fn scripted_players() -> Vec<&'static str> {
    Scripted::ALL.iter().map(|s| s.name()).collect()
}

/// A Python callable as a player: the observation dict in, `[function id, x, y, x2, y2]`
/// out. The first error it raises is kept and stops every lane of the evaluation.
pub struct CallablePlayer {
    pub callable: Arc<Py<PyAny>>,
    pub error: Arc<Mutex<Option<Error>>>,
}

impl CallablePlayer {
    fn call(&self, obs: &Observation) -> Result<Action> {
        Python::attach(|py| {
            let row: Vec<i64> = self
                .callable
                .bind(py)
                .call1((convert::observation(py, obs)?,))?
                .extract()?;
            let row: [i64; 5] = row.try_into().map_err(|row: Vec<i64>| {
                Error::value(format!(
                    "the player must return [function id, x, y, x2, y2], not {} numbers",
                    row.len()
                ))
            })?;
            convert::action_row(convert::function(row[0])?, row, obs.size)
        })
    }
}

impl Player for CallablePlayer {
    fn name(&self) -> &str {
        "python"
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let stopped = self.error.lock().map_or(true, |e| e.is_some());
        let result = if stopped {
            Err(None)
        } else {
            self.call(obs).map_err(Some)
        };
        match result {
            Ok(action) => action,
            Err(error) => {
                if let (Some(error), Ok(mut slot)) = (error, self.error.lock()) {
                    slot.get_or_insert(error);
                }
                // An action the env rejects (no_op takes no point): it ends this lane.
                Action {
                    function: FunctionId::NoOp,
                    points: [Some(Point::new(0, 0)), None],
                }
            }
        }
    }
}
