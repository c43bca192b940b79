//! `skirmish._native`: the Rust side of the Python package. It wraps the library's `Env`,
//! `VecEnv`, scripted players, `evaluate` and `bench_env`; the Gymnasium classes and the
//! PySC2 facade are Python (python/python/skirmish/) over these.
//!
//! Every Rust error becomes a `ValueError` with the Rust message; a panic is caught at the
//! boundary and becomes a `RuntimeError` (the environment it hit is then unusable); the
//! GIL is released while environments step.

use std::fmt::Display;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::env::{
    Action, ActionError, FunctionId, Layer, Observation, Point, TimeStep, env_seed,
};
use skirmish::players::{Player, Scripted};
use skirmish::scenario::{RewardFormula, Scenario, UnitTypes, resolve_scenario};

fn value_error(e: impl Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Runs `f`, turning a panic into a `RuntimeError` instead of letting it unwind into
/// Python.
fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|panic| {
        let message = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("a panic");
        Err(PyRuntimeError::new_err(format!(
            "internal error in skirmish (please report it): {message}"
        )))
    })
}

fn locked<T>(mutex: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    mutex.lock().map_err(|_| {
        PyRuntimeError::new_err("this environment hit an internal error earlier; make a new one")
    })
}

/// A shipped scenario's name or a scenario file, with the unit types file and the
/// overrides the Python constructors take.
fn load_scenario(
    scenario: &str,
    unit_types: Option<&str>,
    screen_size: Option<u32>,
    step_mul: Option<u32>,
    reward: Option<&str>,
) -> PyResult<Scenario> {
    let unit_types = match unit_types {
        Some(path) => UnitTypes::load(std::path::Path::new(path)).map_err(value_error)?,
        None => UnitTypes::shipped(),
    };
    let mut s = resolve_scenario(scenario, &unit_types).map_err(value_error)?;
    // The same bounds as a scenario file's fields.
    if let Some(size) = screen_size {
        if !(8..=1024).contains(&size) {
            return Err(value_error(format!(
                "screen_size {size} is out of range (8 to 1024)"
            )));
        }
        s.screen_size = size;
    }
    if let Some(step_mul) = step_mul {
        if !(1..=10_000).contains(&step_mul) {
            return Err(value_error(format!(
                "step_mul {step_mul} is out of range (1 to 10000)"
            )));
        }
        s.step_mul = step_mul;
    }
    if let Some(name) = reward {
        use serde::Deserialize;
        use serde::de::IntoDeserializer;
        let de: serde::de::value::StrDeserializer<'_, serde::de::value::Error> =
            name.into_deserializer();
        s.reward.formula = RewardFormula::deserialize(de).map_err(|_| {
            value_error(format!(
                "unknown reward {name:?} (known: ltd2_on_damage, ltd2, ltd, ltd2_health, win_loss)"
            ))
        })?;
    }
    Ok(s)
}

/// What Python needs to know of a scenario to build its spaces.
fn scenario_info<'py>(py: Python<'py>, s: &Scenario) -> PyResult<Bound<'py, PyDict>> {
    let info = PyDict::new(py);
    info.set_item("name", &s.name)?;
    info.set_item("screen_size", s.screen_size)?;
    info.set_item("step_mul", s.step_mul)?;
    info.set_item("time_limit_loops", s.time_limit_loops())?;
    // Real seconds at SC2's "faster" speed (22.4 game loops a second).
    info.set_item(
        "time_limit_s",
        s.time_limit_loops() as f32 / skirmish::sim::GAME_LOOPS_PER_SECOND,
    )?;
    info.set_item("camera_width", s.camera_width)?;
    let centre = s.camera_centre();
    info.set_item("camera_centre", (centre.x, centre.y))?;
    let reward = serde_json::to_value(s.reward.formula).map_err(value_error)?;
    info.set_item("reward", reward.as_str().unwrap_or_default())?;
    Ok(info)
}

/// A scenario loaded and checked once (`skirmish.SkirmishEnv`, `VecEnv`, `evaluate` and the
/// bench make one): a shipped name or a file, the unit types file, the overrides.
#[pyclass(name = "Scenario", module = "skirmish._native", frozen)]
struct PyScenario {
    scenario: Scenario,
}

#[pymethods]
impl PyScenario {
    #[new]
    #[pyo3(signature = (scenario, unit_types=None, screen_size=None, step_mul=None, reward=None))]
    fn new(
        scenario: &str,
        unit_types: Option<&str>,
        screen_size: Option<u32>,
        step_mul: Option<u32>,
        reward: Option<&str>,
    ) -> PyResult<Self> {
        guarded(|| {
            Ok(Self {
                scenario: load_scenario(scenario, unit_types, screen_size, step_mul, reward)?,
            })
        })
    }

    /// The scenario's name, screen size, step_mul, time limit, camera width and centre,
    /// reward.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        scenario_info(py, &self.scenario)
    }
}

/// PySC2's functions as this environment offers them: (id, name, screen points), in the
/// order of the available-actions mask.
#[pyfunction]
fn functions() -> Vec<(u16, &'static str, usize)> {
    FunctionId::ALL
        .iter()
        .map(|f| (f.id(), f.name(), f.points()))
        .collect()
}

/// The feature layers' names, in `feature_screen` order (PySC2's).
#[pyfunction]
fn layers() -> Vec<String> {
    Layer::ALL
        .iter()
        .map(|l| {
            let name = format!("{l:?}");
            // CamelCase to PySC2's snake_case.
            let mut out = String::new();
            for (i, c) in name.chars().enumerate() {
                if c.is_uppercase() && i > 0 {
                    out.push('_');
                }
                out.push(c.to_ascii_lowercase());
            }
            out
        })
        .collect()
}

/// The seed of env `index` of a `VecEnv` seeded `seed`.
#[pyfunction(name = "env_seed")]
fn py_env_seed(seed: u64, index: u64) -> u64 {
    env_seed(seed, index)
}

/// The shipped scenarios' names.
#[pyfunction]
fn shipped_scenarios() -> Vec<&'static str> {
    skirmish::scenario::SHIPPED_SCENARIOS
        .iter()
        .map(|(name, _)| *name)
        .collect()
}

fn point(p: Option<(i64, i64)>, size: usize) -> PyResult<Option<Point>> {
    p.map(|(x, y)| {
        let fits = |v: i64| u32::try_from(v).ok();
        match (fits(x), fits(y)) {
            (Some(x), Some(y)) => Ok(Point::new(x, y)),
            _ => Err(value_error(format!(
                "point ({x}, {y}) is off the {size}x{size} screen"
            ))),
        }
    })
    .transpose()
}

fn function(id: i64) -> PyResult<FunctionId> {
    u16::try_from(id)
        .ok()
        .and_then(FunctionId::from_id)
        .ok_or_else(|| {
            let known: Vec<String> = FunctionId::ALL
                .iter()
                .map(|f| format!("{} ({})", f.name(), f.id()))
                .collect();
            value_error(format!(
                "unknown function id {id} (known: {})",
                known.join(", ")
            ))
        })
}

fn action(
    function_id: i64,
    screen: Option<(i64, i64)>,
    screen2: Option<(i64, i64)>,
    size: usize,
) -> PyResult<Action> {
    Ok(Action {
        function: function(function_id)?,
        points: [point(screen, size)?, point(screen2, size)?],
    })
}

/// One row of a `(N, 5)` action array, `[function id, x, y, x2, y2]`: the points the
/// function takes are read, the others ignored.
fn action_row(row: &[i64], size: usize) -> PyResult<Action> {
    let function = function(row[0])?;
    let p = |i: usize| (row[1 + 2 * i], row[2 + 2 * i]);
    let wanted = function.points();
    Ok(Action {
        function,
        points: [
            point((wanted > 0).then(|| p(0)), size)?,
            point((wanted > 1).then(|| p(1)), size)?,
        ],
    })
}

/// An observation for Python, the arrays of the observation space: (feature_screen
/// uint8 (L, S, S), available_actions int8 (5,), game_loop, own_units, enemy_units, each
/// int32 (1,)).
type PyObservation<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<i8>>,
    Bound<'py, PyArray1<i32>>,
    Bound<'py, PyArray1<i32>>,
    Bound<'py, PyArray1<i32>>,
);

fn available_flags(obs: &Observation) -> [i8; 5] {
    FunctionId::ALL.map(|f| i8::from(obs.is_available(f)))
}

/// A count as the observation space's int32 (counts and game loops stay far below 2^31).
fn int32(value: u32) -> i32 {
    i32::try_from(value).unwrap_or(i32::MAX)
}

fn observation<'py>(py: Python<'py>, obs: &Observation) -> PyResult<PyObservation<'py>> {
    let s = obs.size;
    let screen = PyArray1::from_vec(py, obs.feature_bytes())
        .reshape([Layer::ALL.len(), s, s])?
        .into_any();
    let scalar = |v: u32| PyArray1::from_slice(py, &[int32(v)]);
    Ok((
        screen,
        PyArray1::from_slice(py, &available_flags(obs)),
        scalar(obs.game_loop),
        scalar(obs.own_units),
        scalar(obs.enemy_units),
    ))
}

fn outcome_name(step: &TimeStep) -> Option<&'static str> {
    step.outcome.map(|o| o.name())
}

/// One environment (`skirmish.SkirmishEnv` wraps it).
#[pyclass(module = "skirmish._native")]
struct Env {
    env: Mutex<skirmish::env::Env>,
    scenario: Scenario,
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (scenario, seed=0))]
    fn new(py: Python<'_>, scenario: &PyScenario, seed: u64) -> PyResult<Self> {
        guarded(|| {
            let s = scenario.scenario.clone();
            let env = py.detach(|| skirmish::env::Env::new(s.clone(), seed));
            Ok(Self {
                env: Mutex::new(env),
                scenario: s,
            })
        })
    }

    /// Starts an episode: as a fresh env of `seed` would when given, else the next one.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<PyObservation<'py>> {
        guarded(|| {
            let mut guard = locked(&self.env)?;
            let env: &mut skirmish::env::Env = &mut guard;
            let step = py.detach(|| match seed {
                Some(seed) => env.reset_seeded(seed),
                None => env.reset(),
            });
            observation(py, &step.observation)
        })
    }

    /// Applies the action (PySC2 function id and points) and plays `step_mul` loops:
    /// (observation, reward, last, truncated, outcome). After a last step it starts the
    /// next episode instead.
    #[pyo3(signature = (function, screen=None, screen2=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        function: i64,
        screen: Option<(i64, i64)>,
        screen2: Option<(i64, i64)>,
    ) -> PyResult<(PyObservation<'py>, f32, bool, bool, Option<&'static str>)> {
        guarded(|| {
            let action = action(
                function,
                screen,
                screen2,
                self.scenario.screen_size as usize,
            )?;
            let mut guard = locked(&self.env)?;
            let env: &mut skirmish::env::Env = &mut guard;
            let step = py.detach(|| env.step(&action)).map_err(value_error)?;
            Ok((
                observation(py, &step.observation)?,
                step.reward,
                step.last(),
                step.truncated(),
                outcome_name(&step),
            ))
        })
    }
}

/// A stacked batch of observations: (feature_screen uint8 (N, L, S, S),
/// available_actions int8 (N, 5), game_loop, own_units, enemy_units int32 (N, 1)).
type PyBatch<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

/// The flat buffers of a batch, filled without the GIL.
struct Batch {
    screen: Vec<u8>,
    available: Vec<i8>,
    game_loop: Vec<i32>,
    own: Vec<i32>,
    enemy: Vec<i32>,
}

impl Batch {
    /// A batch whose `feature_screen` bytes are already in `screen` (written by each env's
    /// own task, see [`step_all`]); the small arrays are read here.
    fn of(observations: &[&Observation], screen: Vec<u8>) -> Self {
        Self {
            screen,
            available: observations
                .iter()
                .flat_map(|o| available_flags(o))
                .collect(),
            game_loop: observations.iter().map(|o| int32(o.game_loop)).collect(),
            own: observations.iter().map(|o| int32(o.own_units)).collect(),
            enemy: observations.iter().map(|o| int32(o.enemy_units)).collect(),
        }
    }

    fn into_py(self, py: Python<'_>, size: usize) -> PyResult<PyBatch<'_>> {
        let n = self.game_loop.len();
        Ok((
            PyArray1::from_vec(py, self.screen)
                .reshape([n, Layer::ALL.len(), size, size])?
                .into_any(),
            PyArray1::from_vec(py, self.available)
                .reshape([n, FunctionId::ALL.len()])?
                .into_any(),
            PyArray1::from_vec(py, self.game_loop)
                .reshape([n, 1])?
                .into_any(),
            PyArray1::from_vec(py, self.own).reshape([n, 1])?.into_any(),
            PyArray1::from_vec(py, self.enemy)
                .reshape([n, 1])?
                .into_any(),
        ))
    }
}

/// Runs `work` on every env of `envs` on its pool, each task also writing the bytes of the
/// observation it returns into its env's rows of one stacked buffer: one parallel pass a
/// step, on the env's own threads. Returns the results and the buffer.
fn step_all<R: Send>(
    envs: &mut skirmish::env::VecEnv,
    cells: usize,
    work: impl Fn(usize, &mut skirmish::env::Env) -> (R, Arc<Observation>) + Sync,
) -> (Vec<(R, Arc<Observation>)>, Vec<u8>) {
    let mut screen = vec![0u8; envs.len() * cells];
    let rows: Vec<Mutex<&mut [u8]>> = screen.chunks_mut(cells).map(Mutex::new).collect();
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

/// N environments stepped on a thread pool of their own, the GIL released
/// (`skirmish.VecEnv` wraps it). Env i is seeded `env_seed(seed, i)`.
#[pyclass(module = "skirmish._native")]
struct VecEnv {
    envs: Mutex<skirmish::env::VecEnv>,
    scenario: Scenario,
}

/// What a batch step returns: (observations, rewards, terminated, truncated, outcome
/// codes (0 none, 1 win, 2 draw, 3 loss), the final observations of the envs that
/// ended, stacked, or None when none did).
type PyBatchStep<'py> = (
    PyBatch<'py>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<u8>>,
    Option<PyBatch<'py>>,
);

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (scenario, num_envs, seed=0, threads=1))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        num_envs: usize,
        seed: u64,
        threads: usize,
    ) -> PyResult<Self> {
        guarded(|| {
            if num_envs == 0 {
                return Err(value_error("num_envs must be at least 1"));
            }
            if threads == 0 {
                return Err(value_error("threads must be at least 1"));
            }
            let s = scenario.scenario.clone();
            let envs = py.detach(|| skirmish::env::VecEnv::new(&s, num_envs, seed, threads));
            Ok(Self {
                envs: Mutex::new(envs),
                scenario: s,
            })
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        Ok(locked(&self.envs)?.len())
    }

    /// Starts an episode in every env (env i as a fresh env of `env_seed(seed, i)` when
    /// `seed` is given).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<PyBatch<'py>> {
        guarded(|| {
            let mut guard = locked(&self.envs)?;
            let envs: &mut skirmish::env::VecEnv = &mut guard;
            let size = self.scenario.screen_size as usize;
            let cells = Layer::ALL.len() * size * size;
            let batch = py.detach(|| {
                let (steps, screen) = step_all(envs, cells, |i, env| {
                    let step = match seed {
                        Some(seed) => env.reset_seeded(env_seed(seed, i as u64)),
                        None => env.reset(),
                    };
                    ((), step.observation)
                });
                let observations: Vec<&Observation> = steps.iter().map(|(_, o)| &**o).collect();
                Batch::of(&observations, screen)
            });
            batch.into_py(py, size)
        })
    }

    /// Steps env i with row i of `actions` (`int64`, `(N, 5)`: function id, x, y, x2, y2).
    /// Every action is checked first: one invalid action raises and no env steps. An env
    /// whose episode ends is reset at once; its last observation is in the final batch.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, i64>,
    ) -> PyResult<PyBatchStep<'py>> {
        guarded(|| {
            let mut guard = locked(&self.envs)?;
            let envs: &mut skirmish::env::VecEnv = &mut guard;
            let size = self.scenario.screen_size as usize;
            let n = envs.len();
            let shape = actions.shape();
            if shape != [n, 5] {
                return Err(value_error(format!(
                    "actions must have shape ({n}, 5) (function id, x, y, x2, y2), not {shape:?}"
                )));
            }
            let view = actions.as_array();
            let mut parsed = Vec::with_capacity(n);
            for (i, row) in view.rows().into_iter().enumerate() {
                let row: Vec<i64> = row.iter().copied().collect();
                let action = action_row(&row, size)
                    .map_err(|e| value_error(format!("env {i}: {}", e.value(py))))?;
                envs.envs()[i]
                    .validate(&action)
                    .map_err(|e: ActionError| value_error(format!("env {i}: {e}")))?;
                parsed.push(action);
            }
            let cells = Layer::ALL.len() * size * size;
            let (batch, rewards, terminated, truncated, outcomes, finals) = py.detach(|| {
                let (results, screen) = step_all(envs, cells, |i, env| {
                    let step = env.step(&parsed[i]).expect("validated above");
                    // Same-step auto-reset: the batch shows the next episode's first step.
                    let current = if step.last() {
                        env.reset().observation
                    } else {
                        step.observation.clone()
                    };
                    (step, current)
                });
                let current: Vec<&Observation> = results.iter().map(|(_, o)| &**o).collect();
                let batch = Batch::of(&current, screen);
                let steps: Vec<&TimeStep> = results.iter().map(|(s, _)| s).collect();
                // The last observations of the envs that ended (rare: written here).
                let finals = steps.iter().any(|s| s.last()).then(|| {
                    let mut screen = vec![0u8; n * cells];
                    for (row, s) in screen.chunks_mut(cells).zip(&steps) {
                        if s.last() {
                            s.observation.write_feature_bytes(row);
                        }
                    }
                    let last: Vec<&Observation> = steps.iter().map(|s| &*s.observation).collect();
                    Batch::of(&last, screen)
                });
                let outcome_code = |s: &TimeStep| match s.outcome {
                    None => 0u8,
                    Some(skirmish::sim::Outcome::Win) => 1,
                    Some(skirmish::sim::Outcome::Draw) => 2,
                    Some(skirmish::sim::Outcome::Loss) => 3,
                };
                (
                    batch,
                    steps.iter().map(|s| s.reward).collect::<Vec<_>>(),
                    steps.iter().map(|s| s.terminated()).collect::<Vec<_>>(),
                    steps.iter().map(|s| s.truncated()).collect::<Vec<_>>(),
                    steps.iter().map(|s| outcome_code(s)).collect::<Vec<_>>(),
                    finals,
                )
            });
            Ok((
                batch.into_py(py, size)?,
                PyArray1::from_vec(py, rewards),
                PyArray1::from_vec(py, terminated),
                PyArray1::from_vec(py, truncated),
                PyArray1::from_vec(py, outcomes),
                finals.map(|f| f.into_py(py, size)).transpose()?,
            ))
        })
    }
}

fn scripted(name: &str) -> PyResult<Scripted> {
    Scripted::ALL
        .into_iter()
        .find(|s| s.name().eq_ignore_ascii_case(name))
        .ok_or_else(|| value_error(format!("unknown player {name:?} (known: NA, R, RA, AWN)")))
}

/// A scripted baseline (NA, R, RA, AWN) seeded as `eval` seeds it: it reads the feature
/// layers and the available actions of an observation and returns a PySC2 action.
#[pyclass(module = "skirmish._native")]
struct ScriptedPlayer {
    player: Mutex<Box<dyn Player>>,
    kind: Scripted,
}

#[pymethods]
impl ScriptedPlayer {
    #[new]
    #[pyo3(signature = (name, seed=0))]
    fn new(name: &str, seed: u64) -> PyResult<Self> {
        let kind = scripted(name)?;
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
    ) -> PyResult<(u16, Option<(u32, u32)>, Option<(u32, u32)>)> {
        guarded(|| {
            let shape = feature_screen.shape();
            if shape[0] != Layer::ALL.len() || shape[1] != shape[2] {
                return Err(value_error(format!(
                    "feature_screen must have shape ({}, S, S), not {shape:?}",
                    Layer::ALL.len()
                )));
            }
            if available.len() != FunctionId::ALL.len() {
                return Err(value_error(format!(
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

/// A Python callable as a player: observation arrays in, `(function id, x, y, x2, y2)`
/// out. The first error it raises is kept and stops every lane of the evaluation.
struct CallablePlayer {
    callable: Arc<Py<PyAny>>,
    error: Arc<Mutex<Option<PyErr>>>,
}

impl CallablePlayer {
    fn call(&self, obs: &Observation) -> PyResult<Action> {
        Python::attach(|py| {
            let (screen, available, game_loop, own, enemy) = observation(py, obs)?;
            let row: Vec<i64> = self
                .callable
                .bind(py)
                .call1((screen, available, game_loop, own, enemy))?
                .extract()?;
            if row.len() != 5 {
                return Err(value_error(format!(
                    "the player must return [function id, x, y, x2, y2], not {} numbers",
                    row.len()
                )));
            }
            action_row(&row, obs.size)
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

/// `eval`'s score row for a scripted player (by name) or a Python callable, with the
/// command line's seeds: dict(scenario, player, episodes, wins, draws, losses, score).
#[pyfunction]
#[pyo3(signature = (player, scenario, episodes, seed=0, threads=1, name=None))]
fn evaluate<'py>(
    py: Python<'py>,
    player: Bound<'py, PyAny>,
    scenario: &PyScenario,
    episodes: u32,
    seed: u64,
    threads: usize,
    name: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        if episodes == 0 {
            return Err(value_error("episodes must be at least 1"));
        }
        let s = &scenario.scenario;
        let progress = indicatif::ProgressBar::hidden();
        let threads = threads.max(1);
        let row = if let Ok(kind) = player.extract::<String>() {
            let kind = scripted(&kind)?;
            py.detach(|| {
                skirmish::eval::evaluate(
                    s,
                    kind.name(),
                    &|seed| kind.player(seed),
                    episodes,
                    seed,
                    threads,
                    &progress,
                    None,
                )
            })
            .map_err(value_error)?
        } else {
            if !player.is_callable() {
                return Err(value_error(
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
            let result = py.detach(|| {
                skirmish::eval::evaluate(s, &label, &make, episodes, seed, threads, &progress, None)
            });
            if let Some(e) = locked(&error)?.take() {
                return Err(e);
            }
            result.map_err(value_error)?
        };
        let out = PyDict::new(py);
        out.set_item("scenario", row.scenario)?;
        out.set_item("player", row.player)?;
        out.set_item("episodes", row.episodes)?;
        out.set_item("wins", row.wins)?;
        out.set_item("draws", row.draws)?;
        out.set_item("losses", row.losses)?;
        out.set_item("score", row.score)?;
        Ok(out)
    })
}

/// `skirmish bench env` in this process: agent steps/s of `threads` envs played by RA.
#[pyfunction]
#[pyo3(signature = (scenario, seconds=3.0, threads=1))]
fn bench_env(py: Python<'_>, scenario: &PyScenario, seconds: f64, threads: usize) -> PyResult<f64> {
    guarded(|| {
        let s = &scenario.scenario;
        Ok(py.detach(|| skirmish::bench::bench_env(s, seconds, threads.max(1)).agent_steps_per_s))
    })
}

/// Raises a panic inside Rust: what the tests use to see that none crosses the boundary.
#[pyfunction]
fn _panic_for_test() -> PyResult<()> {
    guarded(|| panic!("a deliberate panic"))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    m.add_class::<ScriptedPlayer>()?;
    m.add_function(wrap_pyfunction!(functions, m)?)?;
    m.add_function(wrap_pyfunction!(layers, m)?)?;
    m.add_function(wrap_pyfunction!(py_env_seed, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(bench_env, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    Ok(())
}
