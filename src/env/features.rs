//! The network input: a C x S x S float tensor built from the feature layers by the
//! scenario's feature configuration, and a compact u8 form of the same for replay memory.
//!
//! Channels, in order: self, enemy (player_relative one-hot), selected, one per hit-point
//! category, one per shield category (if shield thresholds are set), buffs (if enabled).
//! A value below the first threshold is category 0, and so on. Pixels without a unit
//! are 0 in every channel.

use super::screen::{Layer, PLAYER_ENEMY, PLAYER_SELF};
use crate::scenario::FeatureConfig;

/// How many input channels a configuration gives (Marines: 6, Stalkers: 11).
pub fn channels(config: &FeatureConfig) -> usize {
    3 + categories(&config.hp_thresholds) + shield_channels(config) + usize::from(config.buffs)
}

fn categories(thresholds: &[f32]) -> usize {
    thresholds.len() + 1
}

fn shield_channels(config: &FeatureConfig) -> usize {
    if config.shield_thresholds.is_empty() {
        0
    } else {
        categories(&config.shield_thresholds)
    }
}

fn category(value: u16, thresholds: &[f32]) -> u8 {
    thresholds
        .iter()
        .take_while(|t| value as f32 >= **t)
        .count() as u8
}

/// Per pixel, the handful of small codes the tensor is made of: 4 bytes a pixel instead
/// of C floats. Codes: player (0 none, 1 self, 2 enemy), selected, hp category + 1,
/// shield category + 1 (0: no unit), buffs.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct CompactState {
    pub size: usize,
    /// Code-major: `codes[k * S * S + y * S + x]`.
    pub codes: Vec<u8>,
}

const CODES: usize = 5;

impl CompactState {
    pub fn from_layers(layers: &[u16], size: usize, config: &FeatureConfig) -> Self {
        let cells = size * size;
        let layer = |l: Layer| &layers[l as usize * cells..(l as usize + 1) * cells];
        let (player, selected, hp, shields, buffs) = (
            layer(Layer::PlayerRelative),
            layer(Layer::Selected),
            layer(Layer::UnitHitPoints),
            layer(Layer::UnitShields),
            layer(Layer::Buffs),
        );
        let mut codes = vec![0u8; CODES * cells];
        for cell in 0..cells {
            let who = match player[cell] {
                PLAYER_SELF => 1,
                PLAYER_ENEMY => 2,
                _ => continue,
            };
            codes[cell] = who;
            codes[cells + cell] = selected[cell].min(1) as u8;
            codes[2 * cells + cell] = category(hp[cell], &config.hp_thresholds) + 1;
            codes[3 * cells + cell] = category(shields[cell], &config.shield_thresholds) + 1;
            codes[4 * cells + cell] = u8::from(buffs[cell] > 0);
        }
        Self { size, codes }
    }

    /// The network input, `channels(config) * S * S` floats, channel-major.
    pub fn to_tensor(&self, config: &FeatureConfig) -> Vec<f32> {
        let mut out = vec![0.0; channels(config) * self.size * self.size];
        self.write_tensor(config, &mut out);
        out
    }

    /// Writes the network input into `out` (a batch slot), which must be zeroed.
    pub fn write_tensor(&self, config: &FeatureConfig, out: &mut [f32]) {
        let cells = self.size * self.size;
        assert_eq!(out.len(), channels(config) * cells, "tensor slot size");
        let hp_base = 3;
        let shield_base = hp_base + categories(&config.hp_thresholds);
        let buff_base = shield_base + shield_channels(config);
        let has_shields = !config.shield_thresholds.is_empty();
        for cell in 0..cells {
            let who = self.codes[cell];
            if who == 0 {
                continue;
            }
            let mut set = |channel: usize| out[channel * cells + cell] = 1.0;
            set(who as usize - 1);
            if self.codes[cells + cell] == 1 {
                set(2);
            }
            set(hp_base + self.codes[2 * cells + cell] as usize - 1);
            if has_shields {
                set(shield_base + self.codes[3 * cells + cell] as usize - 1);
            }
            if config.buffs && self.codes[4 * cells + cell] == 1 {
                set(buff_base);
            }
        }
    }
}
