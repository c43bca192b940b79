//! The scenario file format as read from TOML, and its validation into a [`Scenario`]
//! with errors that name the file, line and field.

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::definition::*;
use super::source::{AssetError, Source};
use super::unit_types::{Check, UnitTypes};
use crate::sim::spawn;
use bevy::math::Vec2;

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
        raw.check(&source, unit_types)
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
    /// SC2 game seconds (16 game loops each), as the maps' `TimerStart(..., c_timeGame)`.
    #[serde(default)]
    time_limit_game_s: Option<Spanned<f32>>,
    #[serde(default)]
    time_limit_loops: Option<Spanned<i64>>,
    /// Read only to say what replaced it.
    #[serde(default)]
    time_limit_s: Option<Spanned<toml::Value>>,
    #[serde(default)]
    camera_offset: Option<Spanned<[f32; 2]>>,
    player: ArmyFile,
    enemy: ArmyFile,
    #[serde(default)]
    spawn: SpawnFile,
    #[serde(default)]
    opening: OpeningFile,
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
    /// The map's own hit points for this army's units (SMAC's maps override `LifeMax`).
    #[serde(default)]
    hp: Option<Spanned<f32>>,
    /// The army's units are passive (see `UnitType::passive`).
    #[serde(default)]
    passive: bool,
    /// Further unit types, created after the first (a mixed army).
    #[serde(default)]
    then: Vec<GroupFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GroupFile {
    unit: Spanned<String>,
    count: Spanned<i64>,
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
    boxes: Option<Spanned<Vec<BoxFile>>>,
    points: Option<Spanned<[PointsFile; 2]>>,
    edge_margin: Option<Spanned<f32>>,
    separation: Option<Spanned<f32>>,
    gap: Option<Spanned<f32>>,
}

/// One army's creation points: `[x, y]` for all its groups, or `[[x, y], ...]` one per group.
#[derive(Deserialize)]
#[serde(untagged)]
enum PointsFile {
    One([f32; 2]),
    PerGroup(Vec<[f32; 2]>),
}

impl PointsFile {
    fn points(&self) -> Vec<[f32; 2]> {
        match self {
            PointsFile::One(p) => vec![*p],
            PointsFile::PerGroup(points) => points.clone(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxFile {
    min: [f32; 2],
    max: [f32; 2],
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct OpeningFile {
    attack_move_to: Option<Spanned<TargetFile>>,
    #[serde(default)]
    preselect: bool,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum TargetFile {
    Named(String),
    Point([f32; 2]),
    Between { between: [[f32; 2]; 2] },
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
    range: &std::ops::RangeInclusive<u32>,
) -> Result<u32, AssetError> {
    let x = *v.get_ref();
    let (lo, hi) = (*range.start(), *range.end());
    if (i64::from(lo)..=i64::from(hi)).contains(&x) {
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

/// The longest time limit a file may set: an hour of game time.
const MAX_TIME_LIMIT_LOOPS: u32 = 3600 * GAME_LOOPS_PER_GAME_SECOND as u32;

impl ScenarioFile {
    /// The time limit in game loops: exactly one of `time_limit_game_s` and `time_limit_loops`.
    fn time_limit(&self, source: &Source, check: &Check) -> Result<u32, AssetError> {
        if let Some(old) = &self.time_limit_s {
            return Err(source.error(
                old.span(),
                "time_limit_s",
                "is no longer read (its unit was ambiguous): write time_limit_game_s (SC2 game \
                 seconds of 16 game loops, as the reference maps' timers count) or time_limit_loops",
            ));
        }
        match (&self.time_limit_game_s, &self.time_limit_loops) {
            (Some(seconds), None) => {
                let limit = MAX_TIME_LIMIT_LOOPS as f32 / GAME_LOOPS_PER_GAME_SECOND;
                let s = check.value(
                    seconds,
                    "time_limit_game_s",
                    |x| x > 0.0 && x <= limit,
                    &format!("in (0, {limit}]"),
                )?;
                Ok(((s * GAME_LOOPS_PER_GAME_SECOND).round() as u32).max(1))
            }
            (None, Some(loops)) => integer_in(
                source,
                loops,
                "time_limit_loops",
                &(1..=MAX_TIME_LIMIT_LOOPS),
            ),
            (Some(_), Some(loops)) => Err(source.error(
                loops.span(),
                "time_limit_loops",
                "give the time limit once: time_limit_game_s or time_limit_loops, not both",
            )),
            (None, None) => Err(source.error(
                0..0,
                "time_limit_game_s",
                "missing field `time_limit_game_s` (or `time_limit_loops`): the episode's time limit",
            )),
        }
    }

    fn check(&self, source: &Source, unit_types: &UnitTypes) -> Result<Scenario, AssetError> {
        let check = Check {
            source,
            prefix: String::new(),
        };
        let map_width = check.positive(&self.map.width, "map.width")?;
        let map_height = check.positive(&self.map.height, "map.height")?;
        let map = Vec2::new(map_width, map_height);
        let spawn = self.spawn_config(&check, map)?;
        let player = self.army("player", &self.player, unit_types, &spawn, source, map)?;
        let enemy = self.army("enemy", &self.enemy, unit_types, &spawn, source, map)?;
        if let (Some(points), Some(given)) = (&spawn.points, &self.spawn.points) {
            for ((side, army), points) in
                [("player", &player), ("enemy", &enemy)].iter().zip(points)
            {
                if points.len() != 1 && points.len() != army.group_count() {
                    return Err(source.error(
                        given.span(),
                        "spawn.points",
                        format!(
                            "the {side} has {} groups and {} points: give one point for the \
                             army or one per group",
                            army.group_count(),
                            points.len()
                        ),
                    ));
                }
            }
        }
        if let (Some([a, b]), Some(list)) = (spawn.boxes, &self.spawn.boxes)
            && player.mirrors(&enemy)
            && (a.half_size() - b.half_size()).abs().max_element() > 1e-4
        {
            return Err(source.error(
                list.span(),
                "spawn.boxes",
                "the armies mirror each other (the enemy is the player's point reflection), \
                 so both boxes must have the same size",
            ));
        }
        let time_limit = self.time_limit(source, &check)?;
        let opening = self.opening(source, map)?;
        let camera_offset = match &self.camera_offset {
            None => [0.0, 0.0],
            Some(v) if v.get_ref().iter().all(|x| x.is_finite()) => *v.get_ref(),
            Some(v) => {
                return Err(source.error(
                    v.span(),
                    "camera_offset",
                    format!("{:?} is not allowed: must be finite", v.get_ref()),
                ));
            }
        };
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
            screen_size: self.screen_size.as_ref().map_or(Ok(84), |v| {
                integer_in(source, v, "screen_size", &SCREEN_SIZES)
            })?,
            step_mul: self
                .step_mul
                .as_ref()
                .map_or(Ok(8), |v| integer_in(source, v, "step_mul", &STEP_MULS))?,
            time_limit,
            camera_offset,
            player,
            enemy,
            spawn,
            opening,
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

    /// The `[spawn]` table on a map of size `map`.
    fn spawn_config(&self, check: &Check, map: Vec2) -> Result<SpawnConfig, AssetError> {
        let boxes = match &self.spawn.boxes {
            None => None,
            Some(list) => {
                let bad = |message: String| check.source.error(list.span(), "spawn.boxes", message);
                let [a, b] = list.get_ref().as_slice() else {
                    return Err(bad(format!(
                        "{} boxes given: need exactly two (the armies' spawn regions)",
                        list.get_ref().len()
                    )));
                };
                let boxes = [a, b].map(|b| SpawnBox {
                    min: b.min,
                    max: b.max,
                });
                for (i, &SpawnBox { min, max }) in boxes.iter().enumerate() {
                    if !(on_map(map, min) && on_map(map, max) && min[0] < max[0] && min[1] < max[1])
                    {
                        return Err(bad(format!(
                            "box {} ({min:?} to {max:?}) is not allowed: min must be below max \
                             on both axes, and both corners on the {} x {} map",
                            i + 1,
                            map.x,
                            map.y
                        )));
                    }
                }
                Some(boxes)
            }
        };
        let length = |value: &Option<Spanned<f32>>, field: &str, default: f32| {
            value
                .as_ref()
                .map_or(Ok(default), |v| check.non_negative(v, field))
        };
        let points = match &self.spawn.points {
            Some(points) if boxes.is_some() => {
                return Err(check.source.error(
                    points.span(),
                    "spawn.points",
                    "give one layout: spawn.boxes or spawn.points, not both",
                ));
            }
            Some(points) => {
                let armies = points.get_ref().each_ref().map(PointsFile::points);
                let flat = armies.iter().flatten();
                if armies.iter().any(Vec::is_empty) || !flat.clone().all(|p| on_map(map, *p)) {
                    return Err(check.source.error(
                        points.span(),
                        "spawn.points",
                        format!(
                            "{armies:?} is not allowed: each army needs its point (or one per \
                             group), every point on the {} x {} map",
                            map.x, map.y
                        ),
                    ));
                }
                Some(armies)
            }
            None => None,
        };
        let cluster = SpawnConfig::CLUSTER;
        Ok(SpawnConfig {
            boxes,
            points,
            edge_margin: length(
                &self.spawn.edge_margin,
                "spawn.edge_margin",
                cluster.edge_margin,
            )?,
            separation: length(
                &self.spawn.separation,
                "spawn.separation",
                cluster.separation,
            )?,
            gap: length(&self.spawn.gap, "spawn.gap", cluster.gap)?,
        })
    }

    /// One side's army (`side`: "player" or "enemy"), checked to fit the map.
    fn army(
        &self,
        side: &str,
        army: &ArmyFile,
        unit_types: &UnitTypes,
        spawn: &SpawnConfig,
        source: &Source,
        map: Vec2,
    ) -> Result<Army, AssetError> {
        let unit_named = |name: &Spanned<String>, field: &str| {
            unit_types.get(name.get_ref()).cloned().ok_or_else(|| {
                source.error(
                    name.span(),
                    field,
                    format!(
                        "unknown unit type `{}` (known: {})",
                        name.get_ref(),
                        unit_types.names().join(", ")
                    ),
                )
            })
        };
        let check = Check {
            source,
            prefix: format!("{side}."),
        };
        let mut unit = unit_named(&army.unit, &format!("{side}.unit"))?;
        let mut then = Vec::with_capacity(army.then.len());
        for group in &army.then {
            let n = check.count(&group.count, "then.count", 1..=1000)?;
            then.push((unit_named(&group.unit, &format!("{side}.then.unit"))?, n));
        }
        let count_field = format!("{side}.count");
        let bad_count = |message: String| source.error(army.count.span(), &count_field, message);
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
        if matches!(count, Count::Range { .. }) && !then.is_empty() {
            return Err(bad_count(
                "a count range is not allowed in a mixed army (one with `then`): give a number"
                    .to_string(),
            ));
        }
        let hp = match &army.hp {
            Some(hp) => Some(check.positive(hp, "hp")?),
            None => None,
        };
        for unit in std::iter::once(&mut unit).chain(then.iter_mut().map(|(u, _)| u)) {
            unit.hp = hp.unwrap_or(unit.hp);
            unit.passive = army.passive;
        }
        let army = Army { unit, count, then };
        self.check_fit(&army, spawn, map).map_err(bad_count)?;
        Ok(army)
    }

    /// Whether `army` fits the map as `spawn` places it, checked for every unit at its
    /// largest unit's size; the reason if not.
    fn check_fit(&self, army: &Army, spawn: &SpawnConfig, map: Vec2) -> Result<(), String> {
        let unit = army
            .unit_types()
            .max_by(|a, b| a.radius.total_cmp(&b.radius))
            .expect("an army has a unit type")
            .clone();
        let count = Count::Fixed(army.max_units());
        let (map_width, map_height) = (map.x, map.y);
        if spawn.points.is_some() || (spawn.boxes.is_some() && self.mechanics.spawn_boxes) {
            // Placement moves units apart wherever there is room on the map; a square
            // lattice of the unit's diameter is room enough for sure.
            let pitch = 2.0 * unit.radius;
            let lattice = (map_width / pitch).floor() * (map_height / pitch).floor();
            if count.max() as f32 > lattice / 2.0 {
                return Err(format!(
                    "{} {}s cannot fit: a {map_width} x {map_height} map has room for {} \
                     units of radius {} per side",
                    count.max(),
                    unit.name,
                    (lattice / 2.0) as u32,
                    unit.radius
                ));
            }
        } else {
            // Each army must fit in its half of the map, clear of the edges and of the
            // other army, in the densest arrangement at least (the spawner falls back to it).
            let dense = spawn::densest_cluster(count.max(), unit.radius, spawn.gap);
            let need = 2.0 * spawn::shape_extent(&dense, unit.radius);
            let room = 2.0 * spawn::half_room_of(map_width, map_height, spawn);
            if need.x > room.x || need.y > room.y {
                return Err(format!(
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
                ));
            }
        }
        Ok(())
    }

    /// The `[opening]` table: where the enemy attack-moves at spawn.
    fn opening(&self, source: &Source, map: Vec2) -> Result<Opening, AssetError> {
        let attack_move_to = match &self.opening.attack_move_to {
            None => OpeningTarget::PlayerSpawnCentre,
            Some(target) => {
                let bad = |message: String| {
                    source.error(target.span(), "opening.attack_move_to", message)
                };
                let points: &[[f32; 2]] = match target.get_ref() {
                    TargetFile::Named(_) => &[],
                    TargetFile::Point(p) => std::slice::from_ref(p),
                    TargetFile::Between { between } => between,
                };
                if let Some(off) = points.iter().find(|p| !on_map(map, **p)) {
                    return Err(bad(format!(
                        "{off:?} is not on the {} x {} map",
                        map.x, map.y
                    )));
                }
                match target.get_ref() {
                    TargetFile::Named(name) if name == "player_spawn_centre" => {
                        OpeningTarget::PlayerSpawnCentre
                    }
                    TargetFile::Named(name) => {
                        return Err(bad(format!(
                            "`{name}` is not allowed: \"player_spawn_centre\", a point [x, y] \
                             or {{ between = [[x, y], [x, y]] }}"
                        )));
                    }
                    TargetFile::Point(p) => OpeningTarget::Point(*p),
                    TargetFile::Between { between: [a, b] } => OpeningTarget::Between(*a, *b),
                }
            }
        };
        Ok(Opening {
            attack_move_to,
            preselect: self.opening.preselect,
        })
    }
}

/// Whether `p` is a finite point on a map of size `map`.
fn on_map(map: Vec2, p: [f32; 2]) -> bool {
    let p = Vec2::from(p);
    p.is_finite() && p.cmpge(Vec2::ZERO).all() && p.cmple(map).all()
}
