//! Asset files: unit types and scenarios, loaded and validated with precise errors.

mod scenario;
pub(crate) mod source;
mod unit_types;

pub use scenario::{
    Army, Count, FeatureConfig, Mechanic, Mechanics, RewardConfig, RewardFormula,
    SHIPPED_SCENARIOS, Scenario, SpawnConfig, expand_all, resolve_scenario,
};
pub use source::AssetError;
pub use unit_types::{Attribute, Attributes, SHIPPED_UNIT_TYPES, UnitType, UnitTypes, WeaponStats};
