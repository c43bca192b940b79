//! SMAC's maps that our unit types play: the parameters of `smac_maps.py`
//! (oxwhirl/smac at d6aab33, `smac/env/starcraft2/maps/smac_maps.py`) beside the scenario
//! file that sets each map up as its `.SC2Map` does (`scenarios/smac/`).

use crate::scenario::{AssetError, Scenario, UnitTypes};

/// SMAC's race letters: which sides have shields (Protoss) in the feature vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Race {
    Terran,
    Protoss,
    Zerg,
}

/// One SMAC map: `map_param_registry`'s entry and the scenario that plays it.
#[derive(Debug, Clone, Copy)]
pub struct SmacMap {
    pub name: &'static str,
    pub n_agents: usize,
    pub n_enemies: usize,
    /// Agent steps an episode may last (`limit`).
    pub episode_limit: u32,
    pub agent_race: Race,
    pub bot_race: Race,
    /// Bits of the unit-type one-hot (0 on the single-type maps).
    pub unit_type_bits: usize,
    /// Each side's unit types in the order of their one-hot bits (empty without bits).
    /// SMAC numbers the agents' types as the map defines them (`Stalker_RL`, then
    /// `Zealot_RL`) and the enemy's by SC2 id from the Zealot's 73: the orders differ.
    pub ally_types: &'static [&'static str],
    pub enemy_types: &'static [&'static str],
    /// Where the scenario's map corner sits in SMAC's map coordinates: the scenario plays
    /// the map's pathable rectangle, and observations use SMAC's coordinates.
    pub origin: [f32; 2],
    /// The scenario file (`scenarios/smac/NAME.toml`).
    scenario_file: &'static str,
}

/// SMAC's maps measure 32 x 32, all of it the playable area (their `MapInfo`): the
/// state's centre is (16, 16) and its positions are divided by 32.
pub const MAP_SIZE: f32 = 32.0;

macro_rules! smac_map {
    ($name:literal, $agents:literal, $enemies:literal, $limit:literal, $a:ident, $b:ident, $origin:expr) => {
        smac_map!(
            $name, $agents, $enemies, $limit, $a, $b, $origin, NO_TYPES, NO_TYPES
        )
    };
    ($name:literal, $agents:literal, $enemies:literal, $limit:literal, $a:ident, $b:ident, $origin:expr, $ally_types:expr, $enemy_types:expr) => {
        SmacMap {
            name: $name,
            n_agents: $agents,
            n_enemies: $enemies,
            episode_limit: $limit,
            agent_race: Race::$a,
            bot_race: Race::$b,
            unit_type_bits: $ally_types.len(),
            ally_types: &$ally_types,
            enemy_types: &$enemy_types,
            origin: $origin,
            scenario_file: include_str!(concat!("../../scenarios/smac/", $name, ".toml")),
        }
    };
}

/// The band y 8 to 24 of the Marine maps (their cliffs bound it above and below).
const MARINE_BAND: [f32; 2] = [0.0, 8.0];

const STALKERS_AND_ZEALOTS: [&str; 2] = ["Stalker", "Zealot"];
const ZEALOTS_AND_STALKERS: [&str; 2] = ["Zealot", "Stalker"];
const NO_TYPES: [&str; 0] = [];

/// SMAC's maps shipped here, in `smac_maps.py`'s order.
pub const SMAC_MAPS: [SmacMap; 14] = [
    smac_map!("3m", 3, 3, 60, Terran, Terran, MARINE_BAND),
    smac_map!("8m", 8, 8, 120, Terran, Terran, MARINE_BAND),
    smac_map!("25m", 25, 25, 150, Terran, Terran, MARINE_BAND),
    smac_map!("5m_vs_6m", 5, 6, 70, Terran, Terran, MARINE_BAND),
    smac_map!("8m_vs_9m", 8, 9, 120, Terran, Terran, MARINE_BAND),
    smac_map!("10m_vs_11m", 10, 11, 150, Terran, Terran, MARINE_BAND),
    smac_map!("27m_vs_30m", 27, 30, 180, Terran, Terran, MARINE_BAND),
    smac_map!(
        "2s3z",
        5,
        5,
        120,
        Protoss,
        Protoss,
        MARINE_BAND,
        STALKERS_AND_ZEALOTS,
        ZEALOTS_AND_STALKERS
    ),
    smac_map!(
        "3s5z",
        8,
        8,
        150,
        Protoss,
        Protoss,
        MARINE_BAND,
        STALKERS_AND_ZEALOTS,
        ZEALOTS_AND_STALKERS
    ),
    smac_map!("3s_vs_3z", 3, 3, 150, Protoss, Protoss, [0.0, 0.0]),
    smac_map!("3s_vs_4z", 3, 4, 200, Protoss, Protoss, [0.0, 0.0]),
    smac_map!("3s_vs_5z", 3, 5, 250, Protoss, Protoss, [0.0, 0.0]),
    smac_map!("2m_vs_1z", 2, 1, 150, Terran, Protoss, [6.0, 6.0]),
    smac_map!("6h_vs_8z", 6, 8, 150, Zerg, Protoss, [8.0, 8.0]),
];

impl SmacMap {
    /// The map of this name, or an error listing the shipped ones.
    pub fn named(name: &str) -> Result<&'static SmacMap, String> {
        SMAC_MAPS.iter().find(|m| m.name == name).ok_or_else(|| {
            let known: Vec<&str> = SMAC_MAPS.iter().map(|m| m.name).collect();
            format!("unknown SMAC map {name:?} (shipped: {})", known.join(", "))
        })
    }

    /// The scenario that plays the map, on `unit_types`.
    pub fn scenario_with(&self, unit_types: &UnitTypes) -> Result<Scenario, AssetError> {
        Scenario::parse(
            &format!("scenarios/smac/{}.toml", self.name),
            self.scenario_file,
            unit_types,
        )
    }

    /// The scenario on the shipped unit types.
    pub fn scenario(&self) -> Scenario {
        self.scenario_with(&UnitTypes::shipped())
            .expect("shipped SMAC scenarios are valid")
    }

    /// The one-hot bit of an agent's (`ally`) or an enemy's unit type.
    pub fn type_bit(&self, unit_type: &str, ally: bool) -> Option<usize> {
        let types = if ally {
            self.ally_types
        } else {
            self.enemy_types
        };
        types.iter().position(|t| *t == unit_type)
    }

    pub fn shield_bits_ally(&self) -> usize {
        usize::from(self.agent_race == Race::Protoss)
    }

    pub fn shield_bits_enemy(&self) -> usize {
        usize::from(self.bot_race == Race::Protoss)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Count;

    #[test]
    fn every_map_scenario_has_the_registrys_armies() {
        for map in &SMAC_MAPS {
            let scenario = map.scenario();
            assert_eq!(
                scenario.player.max_units(),
                map.n_agents as u32,
                "{}",
                map.name
            );
            assert_eq!(
                scenario.enemy.max_units(),
                map.n_enemies as u32,
                "{}",
                map.name
            );
            assert!(matches!(scenario.player.count, Count::Fixed(_)));
            // Every unit type has its bit where the map has bits.
            for (army, ally) in [(&scenario.player, true), (&scenario.enemy, false)] {
                for unit in army.unit_types() {
                    assert_eq!(
                        map.type_bit(&unit.name, ally).is_some(),
                        map.unit_type_bits > 0
                    );
                }
            }
            assert!(scenario.player.unit.passive && !scenario.enemy.unit.passive);
            // The simulator's own limit comes after SMAC's episode limit.
            assert!(scenario.time_limit_loops() > map.episode_limit * scenario.step_mul);
            let far = [
                map.origin[0] + scenario.map_width,
                map.origin[1] + scenario.map_height,
            ];
            assert!(far.iter().all(|x| *x <= MAP_SIZE), "{}", map.name);
        }
        assert!(SmacMap::named("MMM").unwrap_err().contains("3m, 8m"));
    }
}
