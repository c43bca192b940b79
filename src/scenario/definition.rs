//! The scenario the simulator plays: map, armies, episode rules, and the settings the
//! environment layer reads (camera, screen, step_mul, reward, features).

use bevy::math::Vec2;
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
    /// The time limit in game loops as the file sets it; [`Scenario::time_limit_loops`] is
    /// what an episode plays (it honours [`Mechanics::game_time`]).
    pub time_limit: u32,
    /// Where the camera's centre sits relative to the map's centre, in world units (the
    /// reference maps pan it 3 south: `[0, -3]`).
    pub camera_offset: [f32; 2],
    pub player: Army,
    pub enemy: Army,
    pub spawn: SpawnConfig,
    pub opening: Opening,
    pub reward: RewardConfig,
    pub features: FeatureConfig,
    pub mechanics: Mechanics,
}

/// SC2 mechanics and the reference maps' rules that can be switched off one at a time (all
/// on by default), to see what each contributes (`eval --without ...`, or a `[mechanics]`
/// table in the file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Mechanics {
    /// One order to several units keeps a compact group's formation ("magic box");
    /// off: every unit heads for the clicked point itself.
    pub group_orders: bool,
    /// Idle and attack-moving units notice enemies at their scan range; off: only once
    /// an enemy is within weapon range.
    pub scan_range: bool,
    /// Idle allies (and attack-moving ones with nothing to fight) near a unit that was hit
    /// go after the attacker; off: only the victim responds.
    pub call_for_help: bool,
    /// An idle unit gives up a chase beyond its leash and walks back; off: it chases on.
    pub leash: bool,
    /// Units search for targets in scan range once every 8 game loops, each on its own
    /// phase, as measured on an SC2 client; off: every loop.
    pub scan_slots: bool,
    /// Armies scatter over the scenario's spawn boxes (`[spawn] boxes`); off: one compact
    /// cluster per army in its half of the map, the layout of the older scenarios.
    pub spawn_boxes: bool,
    /// The opening attack-move goes where `[opening]` says (the maps: the centre of the
    /// player's spawn box); off: to the reflection of the enemy army's own centre.
    pub opening_order: bool,
    /// The time limit counts SC2 game time, 16 game loops a game second, as the maps'
    /// `TimerStart(..., c_timeGame)` does; off: 22.4 loops a second (real seconds at
    /// "faster"), which makes every limit 1.4 times as long.
    pub game_time: bool,
    /// The camera sits at the scenario's `camera_offset` from the map's centre; off: on
    /// the centre.
    pub camera_offset: bool,
    /// The attacks of one game loop resolve one at a time in a seeded random order, as
    /// SC2 updates units in a random order: a unit killed earlier in the loop does not
    /// fire; off: all of a loop's attacks are decided first and land together.
    pub loop_order: bool,
    /// Damage lands at the weapon's damage point after the attack starts, and an attack
    /// whose attacker is ordered away or dies first deals nothing; off: at the start.
    pub damage_point: bool,
    /// After its damage, a unit stays in its attack for the weapon's backswing (standing,
    /// keeping its target) unless a new order comes; off: it is free at once.
    pub backswing: bool,
}

impl Default for Mechanics {
    fn default() -> Self {
        Self {
            group_orders: true,
            scan_range: true,
            call_for_help: true,
            leash: true,
            scan_slots: true,
            spawn_boxes: true,
            opening_order: true,
            game_time: true,
            camera_offset: true,
            loop_order: true,
            damage_point: true,
            backswing: true,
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
    ScanSlots,
    SpawnBoxes,
    OpeningOrder,
    GameTime,
    CameraOffset,
    LoopOrder,
    DamagePoint,
    Backswing,
}

impl Mechanics {
    pub fn without(mut self, mechanic: Mechanic) -> Self {
        match mechanic {
            Mechanic::GroupOrders => self.group_orders = false,
            Mechanic::ScanRange => self.scan_range = false,
            Mechanic::CallForHelp => self.call_for_help = false,
            Mechanic::Leash => self.leash = false,
            Mechanic::ScanSlots => self.scan_slots = false,
            Mechanic::SpawnBoxes => self.spawn_boxes = false,
            Mechanic::OpeningOrder => self.opening_order = false,
            Mechanic::GameTime => self.game_time = false,
            Mechanic::CameraOffset => self.camera_offset = false,
            Mechanic::LoopOrder => self.loop_order = false,
            Mechanic::DamagePoint => self.damage_point = false,
            Mechanic::Backswing => self.backswing = false,
        }
        self
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Army {
    pub unit: UnitType,
    pub count: Count,
    /// Further unit types and their fixed counts, created after the first at the same
    /// place (SMAC's 2s3z: 2 Stalkers, then 3 Zealots).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub then: Vec<(UnitType, u32)>,
}

impl Army {
    /// The same types and count rules as `other`: mirrored armies.
    pub fn mirrors(&self, other: &Army) -> bool {
        let groups = |a: &Army| -> Vec<(String, u32)> {
            a.then.iter().map(|(u, n)| (u.name.clone(), *n)).collect()
        };
        self.unit.name == other.unit.name
            && self.count == other.count
            && groups(self) == groups(other)
    }

    /// Every unit type of the army, the first one first.
    pub fn unit_types(&self) -> impl Iterator<Item = &UnitType> {
        std::iter::once(&self.unit).chain(self.then.iter().map(|(u, _)| u))
    }

    /// Each unit type and how many of it, in creation order, with `first` units of the
    /// first type.
    pub fn groups(&self, first: u32) -> impl Iterator<Item = (&UnitType, u32)> {
        std::iter::once((&self.unit, first)).chain(self.then.iter().map(|(u, n)| (u, *n)))
    }

    /// Each unit's type, in creation order, with `first` units of the first type.
    pub fn roster(&self, first: u32) -> Vec<&UnitType> {
        (self.groups(first))
            .flat_map(|(unit, n)| std::iter::repeat_n(unit, n as usize))
            .collect()
    }

    /// The most units the army can have.
    pub fn max_units(&self) -> u32 {
        self.count.max() + self.then.iter().map(|(_, n)| n).sum::<u32>()
    }

    /// How many groups (unit types in creation order) the army has.
    pub fn group_count(&self) -> usize {
        1 + self.then.len()
    }

    /// Units after the first type's.
    pub fn later_units(&self) -> u32 {
        self.then.iter().map(|(_, n)| n).sum()
    }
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

/// Where the armies start. With `boxes`, as the reference maps do it: each unit drawn
/// uniformly in its army's box (a coin decides which box is the player's), the enemy
/// the player's point reflection unit by unit when the armies mirror each other, and
/// overlaps moved apart as SC2 places units. Without (or with [`Mechanics::spawn_boxes`]
/// off): one compact cluster per army in its half of the map, the cluster settings below.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpawnConfig {
    pub boxes: Option<[SpawnBox; 2]>,
    /// Where each army is created, the player's first (SMAC's maps:
    /// `CreateUnitsWithDefaultFacing(n, type, 0, player, point)`): one point for all of an
    /// army's groups, or one per group (2m_vs_1z creates its two Marines apart). SC2's
    /// placement moves each unit off those already there. No coin: the sides keep their
    /// points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<[Vec<[f32; 2]>; 2]>,
    /// Distance kept between a cluster and the map edge.
    pub edge_margin: f32,
    /// Smallest distance between the two clusters' facing edges.
    pub separation: f32,
    /// Free space between neighbouring units of one cluster.
    pub gap: f32,
}

impl SpawnConfig {
    /// The cluster layout with its default settings.
    pub const CLUSTER: SpawnConfig = SpawnConfig {
        boxes: None,
        points: None,
        edge_margin: 0.5,
        separation: 4.0,
        gap: 0.15,
    };
}

/// An axis-aligned rectangle of the map, in world units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpawnBox {
    pub min: [f32; 2],
    pub max: [f32; 2],
}

impl SpawnBox {
    pub fn centre(&self) -> Vec2 {
        (Vec2::from(self.min) + Vec2::from(self.max)) / 2.0
    }
    pub fn half_size(&self) -> Vec2 {
        (Vec2::from(self.max) - Vec2::from(self.min)) / 2.0
    }
    pub fn contains(&self, p: Vec2) -> bool {
        p.cmpge(self.min.into()).all() && p.cmple(self.max.into()).all()
    }
}

/// The episode's opening, as the reference maps' trigger gives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Opening {
    /// Where the built-in opponent's one group attack-move goes.
    pub attack_move_to: OpeningTarget,
    /// The player's units start selected (the maps' `_preselect` variants).
    pub preselect: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum OpeningTarget {
    /// The centre of the player's spawn box (of its cluster, in the cluster layout): the
    /// maps' `OrderTargetingPoint(AbilityCommand("attack", 0), lv_centerPointPlayer1)`.
    PlayerSpawnCentre,
    /// A fixed point of the map.
    Point([f32; 2]),
    /// A point drawn each episode uniformly between two points, one draw per axis (SMAC's
    /// 2m_vs_1z: `libNtve_gf_RandomPointBetweenPoints`; its two points share y, so the draw
    /// is uniform on the segment between them whichever way SC2 draws it).
    Between([f32; 2], [f32; 2]),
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
    /// The reference maps' `LTD2_on_damage`: per damage event, sqrt(life before) -
    /// sqrt(life after) times the damaged unit's own damage per loop. Only life counts:
    /// damage to shields and regeneration are worth nothing.
    Ltd2OnDamage,
    /// +1 win, 0 draw, -1 loss, on the last step only.
    WinLoss,
}

impl RewardFormula {
    pub const ALL: [RewardFormula; 5] = [
        RewardFormula::Ltd2OnDamage,
        RewardFormula::Ltd2,
        RewardFormula::Ltd,
        RewardFormula::Ltd2Health,
        RewardFormula::WinLoss,
    ];

    /// The name scenario files and the Python package use.
    pub fn name(self) -> &'static str {
        match self {
            RewardFormula::Ltd2 => "ltd2",
            RewardFormula::Ltd => "ltd",
            RewardFormula::Ltd2Health => "ltd2_health",
            RewardFormula::Ltd2OnDamage => "ltd2_on_damage",
            RewardFormula::WinLoss => "win_loss",
        }
    }
}

impl std::str::FromStr for RewardFormula {
    type Err = String;

    fn from_str(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                let known: Vec<&str> = Self::ALL.iter().map(|f| f.name()).collect();
                format!("unknown reward {name:?} (known: {})", known.join(", "))
            })
    }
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

/// SC2's game time: catalog times (weapon periods, damage points) and triggers' game-time
/// timers count 16 game loops a game second; "faster" speed plays 22.4 loops a real second.
pub const GAME_LOOPS_PER_GAME_SECOND: f32 = 16.0;

/// The values a scenario's `screen_size` (pixels a side) and `step_mul` (game loops an
/// agent step) may take, in a file or as an override.
pub const SCREEN_SIZES: std::ops::RangeInclusive<u32> = 8..=1024;
pub const STEP_MULS: std::ops::RangeInclusive<u32> = 1..=10_000;

/// Values laid over a scenario's own (the Python constructors' `screen_size`, `step_mul`
/// and `reward`); `None` keeps the scenario's.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Overrides {
    pub screen_size: Option<u32>,
    pub step_mul: Option<u32>,
    pub reward: Option<RewardFormula>,
}

impl Scenario {
    /// The scenario with `overrides` laid over it, checked against the bounds a scenario
    /// file's fields have.
    pub fn with_overrides(mut self, overrides: &Overrides) -> Result<Self, String> {
        let within = |value: u32, range: &std::ops::RangeInclusive<u32>, field: &str| {
            if range.contains(&value) {
                Ok(value)
            } else {
                Err(format!(
                    "{field} {value} is out of range ({} to {})",
                    range.start(),
                    range.end()
                ))
            }
        };
        if let Some(size) = overrides.screen_size {
            self.screen_size = within(size, &SCREEN_SIZES, "screen_size")?;
        }
        if let Some(step_mul) = overrides.step_mul {
            self.step_mul = within(step_mul, &STEP_MULS, "step_mul")?;
        }
        if let Some(formula) = overrides.reward {
            self.reward.formula = formula;
        }
        Ok(self)
    }

    /// The game loops an episode may last.
    pub fn time_limit_loops(&self) -> u32 {
        if self.mechanics.game_time {
            self.time_limit
        } else {
            (self.time_limit as f32 * crate::sim::GAME_LOOPS_PER_SECOND
                / GAME_LOOPS_PER_GAME_SECOND)
                .round() as u32
        }
    }

    /// The camera's centre on the map.
    pub fn camera_centre(&self) -> Vec2 {
        let centre = Vec2::new(self.map_width, self.map_height) / 2.0;
        if self.mechanics.camera_offset {
            centre + Vec2::from(self.camera_offset)
        } else {
            centre
        }
    }

    /// The spawn boxes in play, if the layout uses them.
    pub fn spawn_boxes(&self) -> Option<[SpawnBox; 2]> {
        self.spawn.boxes.filter(|_| self.mechanics.spawn_boxes)
    }

    pub fn with_mechanics(self, mechanics: Mechanics) -> Self {
        Self { mechanics, ..self }
    }

    /// Whether the enemy army is the player's mirrored (same type and count rule):
    /// then one count is drawn per episode and positions are point-reflected.
    pub fn mirrored(&self) -> bool {
        self.player.mirrors(&self.enemy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_formula_names_are_the_scenario_files_names() {
        for formula in RewardFormula::ALL {
            let serde = serde_json::to_value(formula).unwrap();
            assert_eq!(serde.as_str(), Some(formula.name()));
            assert_eq!(formula.name().parse::<RewardFormula>(), Ok(formula));
        }
        let error = "gold".parse::<RewardFormula>().unwrap_err();
        assert!(error.contains("unknown reward \"gold\"") && error.contains("ltd2_on_damage"));
    }
}
