//! Asset files: unit types and scenarios, loaded and validated with precise errors.

mod file;
mod scenario;
mod shipped;
pub(crate) mod source;
mod unit_types;

pub use scenario::{
    Army, Count, FeatureConfig, Mechanic, Mechanics, RewardConfig, RewardFormula, Scenario,
    SpawnConfig,
};
pub use shipped::{SHIPPED_SCENARIOS, expand_all, resolve_scenario};
pub use source::AssetError;
pub use unit_types::{Attribute, Attributes, SHIPPED_UNIT_TYPES, UnitType, UnitTypes, WeaponStats};
