//! Unit types: SC2 statistics as data (`assets/units.toml`).

use serde::Deserialize;
use toml::Spanned;

use super::source::{AssetError, Source};
use crate::sim::GAME_LOOPS_PER_SECOND;

/// SC2 unit attributes, as a bit set so that bonus checks are one AND.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Attributes(u8);

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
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

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeaponStats {
    pub damage: f32,
    /// Extra damage against targets with this attribute.
    pub bonus: Option<(Attribute, f32)>,
    pub cooldown_s: f32,
    /// Edge-to-edge range.
    pub range: f32,
}

impl WeaponStats {
    pub fn cooldown_loops(&self) -> f32 {
        self.cooldown_s * GAME_LOOPS_PER_SECOND
    }
    /// Damage per game loop, the `dpf` of the LTD2 reward.
    pub fn damage_per_loop(&self) -> f32 {
        self.damage / self.cooldown_loops()
    }
}

#[derive(Debug, Clone, PartialEq)]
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
    /// Enemies whose edge comes this close are acquired by idle and attack-moving units.
    pub acquire_range: f32,
    /// Idle allies this close to an attacked unit join the fight ("call for help").
    pub help_radius: f32,
    /// How far an idle unit chases from where it stood before it gives up and returns.
    pub leash: f32,
    pub health_regen_per_s: f32,
    pub shield_regen_per_s: f32,
    pub shield_regen_delay_s: f32,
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
            let unit = entry.validate(&source)?;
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
    acquire_range: Spanned<f32>,
    help_radius: Spanned<f32>,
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
    fn validate(&self, source: &Source) -> Result<UnitType, AssetError> {
        let name = self.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(source.error(self.name.span(), "name", "unit type name is empty"));
        }
        let check = Check {
            source,
            prefix: String::new(),
        };
        let hp = check.positive(&self.hp, "hp")?;
        let shields = check.optional_non_negative(&self.shields, "shields", 0.0)?;
        let weapon_check = Check {
            source,
            prefix: "weapon.".into(),
        };
        let weapon = WeaponStats {
            damage: weapon_check.positive(&self.weapon.damage, "damage")?,
            bonus: match &self.weapon.bonus {
                Some(b) => Some((
                    b.attribute,
                    weapon_check.non_negative(&b.damage, "bonus.damage")?,
                )),
                None => None,
            },
            cooldown_s: weapon_check.positive(&self.weapon.cooldown_s, "cooldown_s")?,
            range: weapon_check.positive(&self.weapon.range, "range")?,
        };
        Ok(UnitType {
            name,
            sc2_id: *self.sc2_id.get_ref(),
            hp,
            shields,
            armour: check.optional_non_negative(&self.armour, "armour", 0.0)?,
            attributes: Attributes::of(&self.attributes),
            weapon,
            radius: check.positive(&self.radius, "radius")?,
            speed: check.positive(&self.speed, "speed")?,
            acquire_range: check.positive(&self.acquire_range, "acquire_range")?,
            help_radius: check.non_negative(&self.help_radius, "help_radius")?,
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
        })
    }
}
