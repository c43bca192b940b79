//! What crosses the boundary: actions from Python, observations as named numpy arrays
//! (the observation space's dtypes and shapes), and the recycled buffers that stacked
//! screens are written into.

use std::sync::{Arc, Mutex, Weak};

use numpy::ndarray::ArrayView;
use numpy::{PyArray, PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::env::{Action, FunctionId, Layer, Observation, Point};

use crate::error::{Error, Result};

/// The observation dict's keys, in the order of the Gymnasium observation space.
pub const KEYS: [&str; 5] = [
    "feature_screen",
    "available_actions",
    "game_loop",
    "own_units",
    "enemy_units",
];

pub fn function(id: i64) -> Result<FunctionId> {
    u16::try_from(id)
        .ok()
        .and_then(FunctionId::from_id)
        .ok_or_else(|| {
            let known: Vec<String> = FunctionId::ALL
                .iter()
                .map(|f| format!("{} ({})", f.name(), f.id()))
                .collect();
            Error::value(format!(
                "unknown function id {id} (known: {})",
                known.join(", ")
            ))
        })
}

fn point(p: Option<(i64, i64)>, size: usize) -> Result<Option<Point>> {
    p.map(|(x, y)| {
        let fits = |v: i64| u32::try_from(v).ok();
        match (fits(x), fits(y)) {
            (Some(x), Some(y)) => Ok(Point::new(x, y)),
            _ => Err(Error::value(format!(
                "point ({x}, {y}) is off the {size}x{size} screen"
            ))),
        }
    })
    .transpose()
}

/// A PySC2 function id and the points it takes.
pub fn action(
    function_id: i64,
    screen: Option<(i64, i64)>,
    screen2: Option<(i64, i64)>,
    size: usize,
) -> Result<Action> {
    Ok(Action {
        function: function(function_id)?,
        points: [point(screen, size)?, point(screen2, size)?],
    })
}

/// The function at `index` in [`FunctionId::ALL`] (the action space's `function`).
pub fn function_at(index: i64) -> Result<FunctionId> {
    usize::try_from(index)
        .ok()
        .and_then(|i| FunctionId::ALL.get(i).copied())
        .ok_or_else(|| {
            let known: Vec<String> = FunctionId::ALL
                .iter()
                .enumerate()
                .map(|(i, f)| format!("{i} {}", f.name()))
                .collect();
            Error::value(format!(
                "function index {index} is out of range (0 to {}: {})",
                FunctionId::ALL.len() - 1,
                known.join(", ")
            ))
        })
}

/// One row of an action array, `[function, x, y, x2, y2]`: the points the function takes
/// are read, the others ignored.
pub fn action_row(function: FunctionId, row: [i64; 5], size: usize) -> Result<Action> {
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

pub fn available_flags(obs: &Observation) -> [i8; 5] {
    FunctionId::ALL.map(|f| i8::from(obs.is_available(f)))
}

pub fn action_mask(obs: &Observation) -> [bool; 5] {
    FunctionId::ALL.map(|f| obs.is_available(f))
}

/// A count as the observation space's int32 (counts and game loops stay far below 2^31).
pub fn int32(value: u32) -> i32 {
    i32::try_from(value).unwrap_or(i32::MAX)
}

/// One observation as the observation dict (`feature_screen` uint8 (L, S, S),
/// `available_actions` int8 (5,), `game_loop`, `own_units`, `enemy_units` int32 (1,)).
pub fn observation<'py>(py: Python<'py>, obs: &Observation) -> Result<Bound<'py, PyDict>> {
    let s = obs.size;
    let screen = PyArray1::from_vec(py, obs.feature_bytes()).reshape([Layer::ALL.len(), s, s])?;
    let scalar = |v: u32| PyArray1::from_slice(py, &[int32(v)]);
    let dict = PyDict::new(py);
    dict.set_item(KEYS[0], screen)?;
    dict.set_item(KEYS[1], PyArray1::from_slice(py, &available_flags(obs)))?;
    dict.set_item(KEYS[2], scalar(obs.game_loop))?;
    dict.set_item(KEYS[3], scalar(obs.own_units))?;
    dict.set_item(KEYS[4], scalar(obs.enemy_units))?;
    Ok(dict)
}

/// Observations stacked as the batched observation dict (`feature_screen` uint8
/// (N, L, S, S), `available_actions` int8 (N, 5), the counts int32 (N, 1)), the screens
/// already written into `screen` (see [`Screens`]).
pub fn batch<'py>(
    py: Python<'py>,
    observations: &[&Observation],
    screen: Bound<'py, PyAny>,
) -> Result<Bound<'py, PyDict>> {
    let n = observations.len();
    let column = |f: &dyn Fn(&Observation) -> u32| -> Result<Bound<'py, PyAny>> {
        let values: Vec<i32> = observations.iter().map(|o| int32(f(o))).collect();
        Ok(PyArray1::from_vec(py, values).reshape([n, 1])?.into_any())
    };
    let available: Vec<i8> = observations
        .iter()
        .flat_map(|o| available_flags(o))
        .collect();
    let dict = PyDict::new(py);
    dict.set_item(KEYS[0], screen)?;
    dict.set_item(
        KEYS[1],
        PyArray1::from_vec(py, available).reshape([n, FunctionId::ALL.len()])?,
    )?;
    dict.set_item(KEYS[2], column(&|o| o.game_loop)?)?;
    dict.set_item(KEYS[3], column(&|o| o.own_units)?)?;
    dict.set_item(KEYS[4], column(&|o| o.enemy_units)?)?;
    Ok(dict)
}

/// The function masks of a batch as booleans, (N, 5).
pub fn action_masks<'py>(
    py: Python<'py>,
    observations: &[&Observation],
) -> Result<Bound<'py, PyAny>> {
    let flags: Vec<bool> = observations.iter().flat_map(|o| action_mask(o)).collect();
    Ok(PyArray1::from_vec(py, flags)
        .reshape([observations.len(), FunctionId::ALL.len()])?
        .into_any())
}

/// Buffers for stacked screens, handed back when numpy lets go of the array that views
/// one. A fresh buffer per step would be zeroed and page-faulted in anew each time (a
/// 16-env 84x84 batch is 0.9 MB), which cost about a tenth of a VecEnv step.
pub struct Screens {
    len: usize,
    free: Arc<Mutex<Vec<Vec<u8>>>>,
}

/// At most this many released buffers are kept.
const KEPT: usize = 4;

impl Screens {
    pub fn new(len: usize) -> Self {
        Self {
            len,
            free: Arc::default(),
        }
    }

    /// A buffer of `len` bytes whose contents are stale: the caller writes every byte.
    pub fn take(&self) -> Vec<u8> {
        let recycled = self.free.lock().ok().and_then(|mut free| free.pop());
        recycled.unwrap_or_else(|| vec![0; self.len])
    }

    /// `bytes` as a numpy uint8 array of `shape`, the buffer coming back here when the
    /// array is freed.
    pub fn array<'py>(
        &self,
        py: Python<'py>,
        bytes: Vec<u8>,
        shape: [usize; 4],
    ) -> Result<Bound<'py, PyAny>> {
        let owner = Bound::new(
            py,
            ScreenBuffer {
                bytes,
                home: Arc::downgrade(&self.free),
            },
        )?;
        let view = ArrayView::from_shape(shape, &owner.get().bytes[..])
            .map_err(|e| Error::Internal(format!("screen buffer shape: {e}")))?;
        // SAFETY: the bytes live in `owner`, which becomes the array's base object and
        // never touches them again until it is freed.
        let array = unsafe { PyArray::borrow_from_array(&view, owner.clone().into_any()) };
        Ok(array.into_any())
    }
}

/// The Python object that owns a stacked screen's bytes (the numpy array's base).
#[pyclass(frozen, module = "skirmish._native")]
struct ScreenBuffer {
    bytes: Vec<u8>,
    home: Weak<Mutex<Vec<Vec<u8>>>>,
}

impl Drop for ScreenBuffer {
    fn drop(&mut self) {
        if let Some(free) = self.home.upgrade()
            && let Ok(mut free) = free.lock()
            && free.len() < KEPT
        {
            free.push(std::mem::take(&mut self.bytes));
        }
    }
}
