//! Unit types: SC2 statistics as data (`assets/units.toml`).

use serde::{Deserialize, Serialize};
use toml::Spanned;

use super::definition::GAME_LOOPS_PER_GAME_SECOND;
use super::source::{AssetError, Source};
use crate::sim::GAME_LOOPS_PER_SECOND;

/// SC2 unit attributes, as a bit set so that bonus checks are one AND.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash, Serialize)]
pub struct Attributes(u8);

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Attribute {
    Light,
    #[serde(alias = "armored")]
    Armoured,
    Biological,
    Mechanical,
    Massive,
    Psionic,
}

impl Attributes {
    pub fn of(list: &[Attribute]) -> Self {
        Self(list.iter().fold(0, |bits, a| bits | (1 << *a as u8)))
    }
    pub fn contains(self, attribute: Attribute) -> bool {
        self.0 & (1 << attribute as u8) != 0
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WeaponStats {
    pub damage: f32,
    /// Extra damage against targets with this attribute.
    pub bonus: Option<(Attribute, f32)>,
    pub cooldown_s: f32,
    /// Edge-to-edge range.
    pub range: f32,
    /// From the attack's start to its damage, in SC2 game seconds (catalog time, 16 game
    /// loops each), as `WeaponData.xml`'s `DamagePoint` gives it.
    pub damage_point_game_s: f32,
    /// After the damage, how long the unit stays in its attack (standing, keeping its
    /// target) unless a new order comes, in SC2 game seconds (`WeaponData.xml`'s `Backswing`).
    pub backswing_game_s: f32,
    /// The damage is dealt at the damage point itself (SC2's Gauss rifle, melee claws);
    /// otherwise the weapon launches a missile then (flight is not modelled: the missiles
    /// launched in one game loop land together at its end, so they can overkill).
    pub instant_hit: bool,
    /// Further hits of one attack after the first (the Zealot's Psi Blades strike twice).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub follow_up: Option<FollowUp>,
}

/// The later hits of an attack whose effect strikes more than once: SC2 runs them as a
/// persistent effect, which the attacker's orders no longer stop once it has begun
/// (`PsiBladesBurst`, liberty.sc2mod `EffectData.xml` lines 1919-1928).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FollowUp {
    /// Hits after the first, each of the weapon's damage.
    pub hits: u32,
    /// Between one hit and the next, in SC2 game seconds (the effect's period).
    pub interval_game_s: f32,
    /// A later hit lands only on a victim within this edge distance of the attacker then
    /// (voidmulti.sc2mod's validator on the Zealot's hits).
    pub reach: f32,
}

impl FollowUp {
    /// Whole game loops between hits (0.28 game seconds: 5 loops).
    pub fn interval_loops(&self) -> u32 {
        whole_loops(self.interval_game_s).max(1)
    }
}

impl WeaponStats {
    pub fn cooldown_loops(&self) -> f32 {
        self.cooldown_s * GAME_LOOPS_PER_SECOND
    }
    /// Whole game loops from the attack's start to its damage: SC2 advances its timers a
    /// loop at a time, so a damage point of 0.05 game seconds (0.8 loops) lands one loop on.
    pub fn damage_point_loops(&self) -> u32 {
        whole_loops(self.damage_point_game_s)
    }
    /// Whole game loops of the backswing (0.75 game seconds: 12 loops).
    pub fn backswing_loops(&self) -> u32 {
        whole_loops(self.backswing_game_s)
    }
    /// Hits per attack.
    pub fn hits(&self) -> u32 {
        1 + self.follow_up.map_or(0, |f| f.hits)
    }
    /// Damage per game loop, the `dpf` of the LTD2 reward.
    pub fn damage_per_loop(&self) -> f32 {
        self.damage * self.hits() as f32 / self.cooldown_loops()
    }
}

/// Game seconds as the whole game loops SC2's timers take to run them out.
fn whole_loops(game_s: f32) -> u32 {
    (game_s * GAME_LOOPS_PER_GAME_SECOND - 1e-4).ceil().max(0.0) as u32
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnitType {
    pub name: String,
    /// SC2's unit type id (Marine 48, ...), what PySC2's `unit_type` layer shows.
    pub sc2_id: u16,
    pub hp: f32,
    pub shields: f32,
    pub armour: f32,
    pub attributes: Attributes,
    pub weapon: WeaponStats,
    pub radius: f32,
    pub speed: f32,
    /// SC2's minimum scan range: the scan range is never less (see [`UnitType::scan_range`]).
    pub min_scan_range: f32,
    /// Idle allies (and attack-moving ones with nothing to fight) within this edge distance
    /// of a unit that was hit go after the attacker ("call for help").
    pub help_radius: f32,
    /// A unit that was hit calls for help against one attacker at most once per this many
    /// game loops.
    pub help_interval_loops: u32,
    /// An idle unit gives up a chase once it is this far, plus its own diameter, from where
    /// it acquired its target, and walks back there.
    pub leash: f32,
    pub health_regen_per_s: f32,
    pub shield_regen_per_s: f32,
    pub shield_regen_delay_s: f32,
    /// SC2's `DefaultAcquireLevel Passive` with `Response Nothing`, as SMAC's maps give
    /// their agents' units: idle, the unit attacks nothing of its own accord, neither an
    /// enemy in range, nor its attacker, nor a call for help. Set by a scenario's army.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub passive: bool,
}

/// How far beyond the weapon's range a unit's scan for targets reaches (SC2 data).
pub const SCAN_BEYOND_RANGE: f32 = 0.5;

impl UnitType {
    /// Edge distance at which idle and attack-moving units notice enemies: SC2's
    /// max(weapon range + 0.5, minimum scan range).
    pub fn scan_range(&self) -> f32 {
        (self.weapon.range + SCAN_BEYOND_RANGE).max(self.min_scan_range)
    }
}

/// Every unit type a scenario may name.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitTypes {
    pub types: Vec<UnitType>,
}

pub const SHIPPED_UNIT_TYPES: &str = include_str!("../../assets/units.toml");
pub const SHIPPED_UNIT_TYPES_FILE: &str = "assets/units.toml";

impl UnitTypes {
    pub fn shipped() -> Self {
        Self::parse(SHIPPED_UNIT_TYPES_FILE, SHIPPED_UNIT_TYPES)
            .expect("shipped unit types are valid")
    }

    pub fn load(path: &std::path::Path) -> Result<Self, AssetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Source::new(&file, "").file_error("-", e.to_string()))?;
        Self::parse(&file, &text)
    }

    pub fn parse(file: &str, text: &str) -> Result<Self, AssetError> {
        let source = Source::new(file, text);
        let raw: UnitTypesFile = source.parse()?;
        let mut types: Vec<UnitType> = Vec::with_capacity(raw.unit.len());
        for entry in raw.unit {
            let unit = entry.check(&source)?;
            if types
                .iter()
                .any(|t| t.name.eq_ignore_ascii_case(&unit.name))
            {
                return Err(source.error(
                    entry.name.span(),
                    "name",
                    format!("unit type `{}` is defined twice", unit.name),
                ));
            }
            types.push(unit);
        }
        if types.is_empty() {
            return Err(
                source.file_error("unit", "no unit types defined (expected [[unit]] tables)")
            );
        }
        Ok(Self { types })
    }

    pub fn get(&self, name: &str) -> Option<&UnitType> {
        self.types
            .iter()
            .find(|t| t.name.eq_ignore_ascii_case(name))
    }

    pub fn names(&self) -> Vec<&str> {
        self.types.iter().map(|t| t.name.as_str()).collect()
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UnitTypesFile {
    #[serde(default)]
    unit: Vec<UnitEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UnitEntry {
    name: Spanned<String>,
    sc2_id: Spanned<u16>,
    hp: Spanned<f32>,
    #[serde(default)]
    shields: Option<Spanned<f32>>,
    #[serde(default)]
    armour: Option<Spanned<f32>>,
    #[serde(default)]
    attributes: Vec<Attribute>,
    radius: Spanned<f32>,
    speed: Spanned<f32>,
    #[serde(default)]
    min_scan_range: Option<Spanned<f32>>,
    help_radius: Spanned<f32>,
    help_interval_loops: Spanned<i64>,
    leash: Spanned<f32>,
    #[serde(default)]
    health_regen_per_s: Option<Spanned<f32>>,
    #[serde(default)]
    shield_regen_per_s: Option<Spanned<f32>>,
    #[serde(default)]
    shield_regen_delay_s: Option<Spanned<f32>>,
    weapon: WeaponEntry,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WeaponEntry {
    damage: Spanned<f32>,
    cooldown_s: Spanned<f32>,
    range: Spanned<f32>,
    #[serde(default)]
    bonus: Option<BonusEntry>,
    #[serde(default)]
    damage_point_game_s: Option<Spanned<f32>>,
    #[serde(default)]
    backswing_game_s: Option<Spanned<f32>>,
    #[serde(default = "instant")]
    instant_hit: bool,
    #[serde(default)]
    follow_up: Option<FollowUpEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FollowUpEntry {
    hits: Spanned<i64>,
    interval_game_s: Spanned<f32>,
    reach: Spanned<f32>,
}

fn instant() -> bool {
    true
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BonusEntry {
    attribute: Attribute,
    damage: Spanned<f32>,
}

/// Checks one spanned number against a rule, naming the field when it fails.
pub(crate) struct Check<'s, 'a> {
    pub source: &'s Source<'a>,
    pub prefix: String,
}

impl Check<'_, '_> {
    pub fn value(
        &self,
        v: &Spanned<f32>,
        field: &str,
        ok: impl Fn(f32) -> bool,
        rule: &str,
    ) -> Result<f32, AssetError> {
        let x = *v.get_ref();
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.source.error(
                v.span(),
                &format!("{}{field}", self.prefix),
                format!("{x} is not allowed: must be {rule}"),
            ))
        }
    }
    pub fn positive(&self, v: &Spanned<f32>, field: &str) -> Result<f32, AssetError> {
        self.value(v, field, |x| x > 0.0, "greater than 0")
    }
    pub fn non_negative(&self, v: &Spanned<f32>, field: &str) -> Result<f32, AssetError> {
        self.value(v, field, |x| x >= 0.0, "at least 0")
    }
    /// A whole number within `range`.
    pub fn count(
        &self,
        v: &Spanned<i64>,
        field: &str,
        range: std::ops::RangeInclusive<u32>,
    ) -> Result<u32, AssetError> {
        let x = *v.get_ref();
        u32::try_from(x)
            .ok()
            .filter(|n| range.contains(n))
            .ok_or_else(|| {
                self.source.error(
                    v.span(),
                    &format!("{}{field}", self.prefix),
                    format!(
                        "{x} is not allowed: must be between {} and {}",
                        range.start(),
                        range.end()
                    ),
                )
            })
    }
    pub fn optional_non_negative(
        &self,
        v: &Option<Spanned<f32>>,
        field: &str,
        default: f32,
    ) -> Result<f32, AssetError> {
        v.as_ref()
            .map_or(Ok(default), |v| self.non_negative(v, field))
    }
}

impl UnitEntry {
    fn check(&self, source: &Source) -> Result<UnitType, AssetError> {
        let name = self.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(source.error(self.name.span(), "name", "unit type name is empty"));
        }
        let check = Check {
            source,
            prefix: String::new(),
        };
        Ok(UnitType {
            name,
            sc2_id: *self.sc2_id.get_ref(),
            hp: check.positive(&self.hp, "hp")?,
            shields: check.optional_non_negative(&self.shields, "shields", 0.0)?,
            weapon: self.weapon.check(source)?,
            armour: check.optional_non_negative(&self.armour, "armour", 0.0)?,
            attributes: Attributes::of(&self.attributes),
            radius: check.positive(&self.radius, "radius")?,
            speed: check.positive(&self.speed, "speed")?,
            min_scan_range: check.optional_non_negative(
                &self.min_scan_range,
                "min_scan_range",
                0.0,
            )?,
            help_radius: check.non_negative(&self.help_radius, "help_radius")?,
            help_interval_loops: check.count(
                &self.help_interval_loops,
                "help_interval_loops",
                1..=100_000,
            )?,
            leash: check.positive(&self.leash, "leash")?,
            health_regen_per_s: check.optional_non_negative(
                &self.health_regen_per_s,
                "health_regen_per_s",
                0.0,
            )?,
            shield_regen_per_s: check.optional_non_negative(
                &self.shield_regen_per_s,
                "shield_regen_per_s",
                0.0,
            )?,
            shield_regen_delay_s: check.optional_non_negative(
                &self.shield_regen_delay_s,
                "shield_regen_delay_s",
                0.0,
            )?,
            passive: false,
        })
    }
}

impl WeaponEntry {
    fn check(&self, source: &Source) -> Result<WeaponStats, AssetError> {
        let check = Check {
            source,
            prefix: "weapon.".into(),
        };
        let weapon = WeaponStats {
            damage: check.positive(&self.damage, "damage")?,
            bonus: match &self.bonus {
                Some(b) => Some((b.attribute, check.non_negative(&b.damage, "bonus.damage")?)),
                None => None,
            },
            cooldown_s: check.positive(&self.cooldown_s, "cooldown_s")?,
            range: check.positive(&self.range, "range")?,
            damage_point_game_s: check.optional_non_negative(
                &self.damage_point_game_s,
                "damage_point_game_s",
                0.0,
            )?,
            backswing_game_s: check.optional_non_negative(
                &self.backswing_game_s,
                "backswing_game_s",
                0.0,
            )?,
            instant_hit: self.instant_hit,
            follow_up: match &self.follow_up {
                Some(f) => Some(FollowUp {
                    hits: check.count(&f.hits, "follow_up.hits", 1..=16)?,
                    interval_game_s: check
                        .positive(&f.interval_game_s, "follow_up.interval_game_s")?,
                    reach: check.positive(&f.reach, "follow_up.reach")?,
                }),
                None => None,
            },
        };
        // The damage must land before the weapon is ready again (one attack at a time).
        if let Some(point) = &self.damage_point_game_s
            && weapon.damage_point_loops() as f32 >= weapon.cooldown_loops()
        {
            return Err(source.error(
                point.span(),
                "weapon.damage_point_game_s",
                format!(
                    "{} is not allowed: the damage point ({} game loops) must be shorter than the \
                     cooldown ({:.1} game loops)",
                    weapon.damage_point_game_s,
                    weapon.damage_point_loops(),
                    weapon.cooldown_loops()
                ),
            ));
        }
        // Likewise its last hit (one effect at a time).
        if let (Some(f), Some(entry)) = (weapon.follow_up, &self.follow_up)
            && (weapon.damage_point_loops() + f.hits * f.interval_loops()) as f32
                >= weapon.cooldown_loops()
        {
            return Err(source.error(
                entry.interval_game_s.span(),
                "weapon.follow_up.interval_game_s",
                format!(
                    "{} is not allowed: the last hit ({} game loops after the start) must come \
                     before the cooldown ends ({:.1} game loops)",
                    f.interval_game_s,
                    weapon.damage_point_loops() + f.hits * f.interval_loops(),
                    weapon.cooldown_loops()
                ),
            ));
        }
        Ok(weapon)
    }
}
