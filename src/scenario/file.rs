//! The scenario file format as read from TOML, and its validation into a [`Scenario`]
//! with errors that name the file, line and field.

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::definition::*;
use super::source::{AssetError, Source};
use super::unit_types::{Check, UnitTypes};
use crate::sim::spawn;

impl Scenario {
    /// Loads a scenario file; unit type names are looked up in `unit_types`.
    pub fn load(path: &Path, unit_types: &UnitTypes) -> Result<Self, AssetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Source::new(&file, "").file_error("-", format!("cannot read: {e}")))?;
        Self::parse(&file, &text, unit_types)
    }

    pub fn parse(file: &str, text: &str, unit_types: &UnitTypes) -> Result<Self, AssetError> {
        let source = Source::new(file, text);
        let raw: ScenarioFile = source.parse()?;
        raw.validate(&source, unit_types)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: Spanned<String>,
    map: MapFile,
    #[serde(default)]
    camera_width: Option<Spanned<f32>>,
    #[serde(default)]
    screen_size: Option<Spanned<i64>>,
    #[serde(default)]
    step_mul: Option<Spanned<i64>>,
    time_limit_s: Spanned<f32>,
    player: ArmyFile,
    enemy: ArmyFile,
    #[serde(default)]
    spawn: SpawnFile,
    #[serde(default)]
    reward: RewardFile,
    features: FeaturesFile,
    #[serde(default)]
    mechanics: Mechanics,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    width: Spanned<f32>,
    height: Spanned<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmyFile {
    unit: Spanned<String>,
    count: Spanned<CountFile>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum CountFile {
    Fixed(i64),
    Range { min: i64, max: i64 },
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SpawnFile {
    edge_margin: Option<Spanned<f32>>,
    separation: Option<Spanned<f32>>,
    gap: Option<Spanned<f32>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RewardFile {
    formula: RewardFormula,
    #[serde(default)]
    win_bonus: f32,
}

impl Default for RewardFile {
    fn default() -> Self {
        Self {
            formula: RewardFormula::Ltd2,
            win_bonus: 0.0,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FeaturesFile {
    hp_thresholds: Spanned<Vec<f32>>,
    #[serde(default)]
    shield_thresholds: Option<Spanned<Vec<f32>>>,
    #[serde(default)]
    buffs: bool,
}

fn integer_in(
    source: &Source,
    v: &Spanned<i64>,
    field: &str,
    lo: i64,
    hi: i64,
) -> Result<u32, AssetError> {
    let x = *v.get_ref();
    if (lo..=hi).contains(&x) {
        Ok(x as u32)
    } else {
        Err(source.error(
            v.span(),
            field,
            format!("{x} is not allowed: must be between {lo} and {hi}"),
        ))
    }
}

fn thresholds(source: &Source, v: &Spanned<Vec<f32>>, field: &str) -> Result<Vec<f32>, AssetError> {
    let list = v.get_ref();
    let ascending = list.windows(2).all(|w| w[0] < w[1]);
    if list.iter().all(|x| x.is_finite() && *x > 0.0) && ascending {
        Ok(list.clone())
    } else {
        Err(source.error(
            v.span(),
            field,
            format!("{list:?} is not allowed: thresholds must be positive and strictly increasing"),
        ))
    }
}

impl ScenarioFile {
    fn validate(&self, source: &Source, unit_types: &UnitTypes) -> Result<Scenario, AssetError> {
        let check = Check {
            source,
            prefix: String::new(),
        };
        let map_width = check.positive(&self.map.width, "map.width")?;
        let map_height = check.positive(&self.map.height, "map.height")?;
        let spawn = SpawnConfig {
            edge_margin: self
                .spawn
                .edge_margin
                .as_ref()
                .map_or(Ok(0.5), |v| check.non_negative(v, "spawn.edge_margin"))?,
            separation: self
                .spawn
                .separation
                .as_ref()
                .map_or(Ok(4.0), |v| check.non_negative(v, "spawn.separation"))?,
            gap: self
                .spawn
                .gap
                .as_ref()
                .map_or(Ok(0.15), |v| check.non_negative(v, "spawn.gap"))?,
        };
        let mut armies = Vec::with_capacity(2);
        for (side, army) in [("player", &self.player), ("enemy", &self.enemy)] {
            let unit = unit_types.get(army.unit.get_ref()).ok_or_else(|| {
                source.error(
                    army.unit.span(),
                    &format!("{side}.unit"),
                    format!(
                        "unknown unit type `{}` (known: {})",
                        army.unit.get_ref(),
                        unit_types.names().join(", ")
                    ),
                )
            })?;
            let count_field = format!("{side}.count");
            let bad_count =
                |message: String| source.error(army.count.span(), &count_field, message);
            let count = match *army.count.get_ref() {
                CountFile::Fixed(n) if n >= 1 => Count::Fixed(n as u32),
                CountFile::Range { min, max } if min >= 1 && min <= max => Count::Range {
                    min: min as u32,
                    max: max as u32,
                },
                CountFile::Fixed(n) => {
                    return Err(bad_count(format!("{n} is not allowed: must be at least 1")));
                }
                CountFile::Range { min, max } => {
                    return Err(bad_count(format!(
                        "{{ min = {min}, max = {max} }} is not allowed: need 1 <= min <= max"
                    )));
                }
            };
            // Each army must fit in its half of the map, clear of the edges and of the other
            // army, in the densest arrangement at least (the spawner falls back to it).
            let dense = spawn::densest_cluster(count.max(), unit.radius, spawn.gap);
            let need = 2.0 * spawn::shape_extent(&dense, unit.radius);
            let room = 2.0 * spawn::half_room_of(map_width, map_height, &spawn);
            if need.x > room.x || need.y > room.y {
                return Err(bad_count(format!(
                    "{} {}s cannot fit: the densest cluster needs {:.1} x {:.1} world units but each side has \
                     {:.1} x {:.1} (map {map_width} x {map_height}, separation {}, edge margin {})",
                    count.max(),
                    unit.name,
                    need.x,
                    need.y,
                    room.x,
                    room.y,
                    spawn.separation,
                    spawn.edge_margin
                )));
            }
            armies.push(Army {
                unit: unit.clone(),
                count,
            });
        }
        let enemy = armies.pop().expect("two armies");
        let player = armies.pop().expect("two armies");
        let name = self.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(source.error(self.name.span(), "name", "scenario name is empty"));
        }
        Ok(Scenario {
            name,
            origin: source.file.to_string(),
            map_width,
            map_height,
            camera_width: self
                .camera_width
                .as_ref()
                .map_or(Ok(24.0), |v| check.positive(v, "camera_width"))?,
            screen_size: self
                .screen_size
                .as_ref()
                .map_or(Ok(84), |v| integer_in(source, v, "screen_size", 8, 1024))?,
            step_mul: self
                .step_mul
                .as_ref()
                .map_or(Ok(8), |v| integer_in(source, v, "step_mul", 1, 10_000))?,
            time_limit_s: check.value(
                &self.time_limit_s,
                "time_limit_s",
                |x| x > 0.0 && x <= 3600.0,
                "in (0, 3600]",
            )?,
            player,
            enemy,
            spawn,
            reward: RewardConfig {
                formula: self.reward.formula,
                win_bonus: self.reward.win_bonus,
            },
            features: FeatureConfig {
                hp_thresholds: thresholds(
                    source,
                    &self.features.hp_thresholds,
                    "features.hp_thresholds",
                )?,
                shield_thresholds: match &self.features.shield_thresholds {
                    Some(v) => thresholds(source, v, "features.shield_thresholds")?,
                    None => Vec::new(),
                },
                buffs: self.features.buffs,
            },
            mechanics: self.mechanics,
        })
    }
}
