//! Asset files: unit types and scenarios, loaded and validated with precise errors.

mod scenario;
mod source;
mod unit_types;

pub use scenario::{
    resolve_scenario, Army, Count, FeatureConfig, RewardConfig, RewardFormula, Scenario, SpawnConfig,
    SHIPPED_SCENARIOS,
};
pub use source::AssetError;
pub use unit_types::{Attribute, Attributes, UnitType, UnitTypes, WeaponStats, SHIPPED_UNIT_TYPES};
