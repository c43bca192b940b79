//! The scenario the simulator plays: map, armies, episode rules, and the settings the
//! environment layer reads (camera, screen, step_mul, reward, features).

use serde::{Deserialize, Serialize};

use super::unit_types::UnitType;

/// Serialize: its bytes are what [`crate::recording::scenario_hash`] hashes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scenario {
    pub name: String,
    /// The file the scenario came from (shipped ones: `scenarios/NAME.toml`), for messages.
    pub origin: String,
    pub map_width: f32,
    pub map_height: f32,
    pub camera_width: f32,
    pub screen_size: u32,
    pub step_mul: u32,
    pub time_limit_s: f32,
    pub player: Army,
    pub enemy: Army,
    pub spawn: SpawnConfig,
    pub reward: RewardConfig,
    pub features: FeatureConfig,
    pub mechanics: Mechanics,
}

/// SC2 order mechanics that can be switched off one at a time (all on by default), to see
/// what each contributes (`eval --without ...`, or a `[mechanics]` table in the file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Mechanics {
    /// One order to several units keeps a compact group's formation ("magic box");
    /// off: every unit heads for the clicked point itself.
    pub group_orders: bool,
    /// Idle and attack-moving units notice enemies at their scan range; off: only once
    /// an enemy is within weapon range.
    pub scan_range: bool,
    /// Idle allies near a unit that was hit go after the attacker; off: only the victim
    /// responds.
    pub call_for_help: bool,
    /// An idle unit gives up a chase beyond its leash and walks back; off: it chases on.
    pub leash: bool,
}

impl Default for Mechanics {
    fn default() -> Self {
        Self {
            group_orders: true,
            scan_range: true,
            call_for_help: true,
            leash: true,
        }
    }
}

/// The name of one switch of [`Mechanics`], for the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Mechanic {
    GroupOrders,
    ScanRange,
    CallForHelp,
    Leash,
}

impl Mechanics {
    pub fn without(mut self, mechanic: Mechanic) -> Self {
        match mechanic {
            Mechanic::GroupOrders => self.group_orders = false,
            Mechanic::ScanRange => self.scan_range = false,
            Mechanic::CallForHelp => self.call_for_help = false,
            Mechanic::Leash => self.leash = false,
        }
        self
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Army {
    pub unit: UnitType,
    pub count: Count,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Count {
    Fixed(u32),
    /// Drawn uniformly per episode, both bounds included.
    Range {
        min: u32,
        max: u32,
    },
}

impl Count {
    pub fn max(self) -> u32 {
        match self {
            Count::Fixed(n) => n,
            Count::Range { max, .. } => max,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpawnConfig {
    /// Distance kept between a cluster and the map edge.
    pub edge_margin: f32,
    /// Smallest distance between the two clusters' facing edges.
    pub separation: f32,
    /// Free space between neighbouring units of one cluster.
    pub gap: f32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardFormula {
    /// LTD2 on health + shields (the default).
    Ltd2,
    /// Like LTD2 but hit points are not square-rooted.
    Ltd,
    /// LTD2 on health only.
    Ltd2Health,
    /// +1 win, 0 draw, -1 loss, on the last step only.
    WinLoss,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RewardConfig {
    pub formula: RewardFormula,
    pub win_bonus: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureConfig {
    /// Category boundaries for hit points: below the first is category 0, and so on.
    pub hp_thresholds: Vec<f32>,
    pub shield_thresholds: Vec<f32>,
    pub buffs: bool,
}

impl Scenario {
    pub fn time_limit_loops(&self) -> u32 {
        (self.time_limit_s * crate::sim::GAME_LOOPS_PER_SECOND).round() as u32
    }

    pub fn with_mechanics(self, mechanics: Mechanics) -> Self {
        Self { mechanics, ..self }
    }

    /// Whether the enemy army is the player's mirrored (same type and count rule):
    /// then one count is drawn per episode and positions are point-reflected.
    pub fn mirrored(&self) -> bool {
        self.player.unit.name == self.enemy.unit.name && self.player.count == self.enemy.count
    }
}
