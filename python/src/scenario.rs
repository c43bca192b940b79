//! `Scenario`: a scenario loaded and checked once, with the constructors' overrides, and
//! the library's lists of scenarios and reward formulas.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use skirmish::scenario::{Overrides, RewardFormula, Scenario, UnitTypes, resolve_scenario};

use crate::error::{Result, guarded};

/// A shipped scenario's name or a scenario file, the unit types file, and the overrides
/// (`skirmish.SkirmishEnv`, `VecEnv`, `evaluate` and the bench make one).
#[pyclass(name = "Scenario", module = "skirmish._native", frozen)]
pub struct PyScenario {
    pub scenario: Scenario,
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
    ) -> Result<Self> {
        guarded(|| {
            let unit_types = match unit_types {
                Some(path) => UnitTypes::load(Path::new(path))?,
                None => UnitTypes::shipped(),
            };
            let overrides = Overrides {
                screen_size,
                step_mul,
                reward: reward.map(str::parse).transpose()?,
            };
            let scenario = resolve_scenario(scenario, &unit_types)?.with_overrides(&overrides)?;
            Ok(Self { scenario })
        })
    }

    /// The scenario's name, screen size, step_mul, time limit, camera width and centre,
    /// and reward formula.
    fn info<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        let s = &self.scenario;
        let info = PyDict::new(py);
        info.set_item("name", &s.name)?;
        info.set_item("screen_size", s.screen_size)?;
        info.set_item("step_mul", s.step_mul)?;
        info.set_item("time_limit_loops", s.time_limit_loops())?;
        // Real seconds at SC2's "faster" speed.
        info.set_item(
            "time_limit_s",
            s.time_limit_loops() as f32 / skirmish::sim::GAME_LOOPS_PER_SECOND,
        )?;
        info.set_item("camera_width", s.camera_width)?;
        let centre = s.camera_centre();
        info.set_item("camera_centre", (centre.x, centre.y))?;
        info.set_item("reward", s.reward.formula.name())?;
        Ok(info)
    }
}

/// The shipped scenarios' names.
#[pyfunction]
pub fn shipped_scenarios() -> Vec<&'static str> {
    skirmish::scenario::SHIPPED_SCENARIOS
        .iter()
        .map(|(name, _)| *name)
        .collect()
}

/// The reward formulas' names (a scenario's `reward`).
#[pyfunction]
pub fn reward_formulas() -> Vec<&'static str> {
    RewardFormula::ALL.iter().map(|f| f.name()).collect()
}
