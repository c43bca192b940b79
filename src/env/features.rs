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

impl FeatureConfig {
    /// The input channels' names, in order (`self`, `hp 15-30`, ...): `channels` of them.
    pub fn channel_names(&self) -> Vec<String> {
        fn categories(what: &str, t: &[f32], out: &mut Vec<String>) {
            for i in 0..=t.len() {
                out.push(match (i.checked_sub(1).map(|j| t[j]), t.get(i)) {
                    (None, Some(hi)) => format!("{what} < {hi}"),
                    (Some(lo), Some(hi)) => format!("{what} {lo}-{hi}"),
                    (Some(lo), None) => format!("{what} >= {lo}"),
                    (None, None) => what.to_string(),
                });
            }
        }
        let mut out = vec!["self".into(), "enemy".into(), "selected".into()];
        categories("hp", &self.hp_thresholds, &mut out);
        if !self.shield_thresholds.is_empty() {
            categories("shields", &self.shield_thresholds, &mut out);
        }
        if self.buffs {
            out.push("buffs".into());
        }
        debug_assert_eq!(out.len(), channels(self));
        out
    }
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
        let layout = ChannelLayout::new(config, cells, out.len());
        for cell in 0..cells {
            if self.codes[cell] != 0 {
                layout.write(|k| self.codes[k * cells + cell], cell, out);
            }
        }
    }
}

/// Where screen cell `cell` (`y * S + x`) goes when an S x S layer is cut into f x f
/// patches (f = `patch`) and laid out patch-major, "space to depth": the layer becomes
/// f * f layers of (S/f)^2 pixels, layer `dy * f + dx` holding each patch's pixel at
/// offset (dy, dx). A network whose first convolution covers exactly one patch then
/// reads its input as a 1x1 convolution does, with no reordering. `patch` must divide S.
pub fn patch_position(cell: usize, size: usize, patch: usize) -> usize {
    if patch == 1 {
        return cell;
    }
    let (y, x, coarse) = (cell / size, cell % size, size / patch);
    ((y % patch) * patch + x % patch) * coarse * coarse + (y / patch) * coarse + x / patch
}

/// Where each code lands among the network's input channels.
struct ChannelLayout {
    cells: usize,
    shield_base: usize,
    buff_base: usize,
    has_shields: bool,
    buffs: bool,
}

impl ChannelLayout {
    const HP_BASE: usize = 3;

    fn new(config: &FeatureConfig, cells: usize, out_len: usize) -> Self {
        assert_eq!(out_len, channels(config) * cells, "tensor slot size");
        let shield_base = Self::HP_BASE + categories(&config.hp_thresholds);
        Self {
            cells,
            shield_base,
            buff_base: shield_base + shield_channels(config),
            has_shields: !config.shield_thresholds.is_empty(),
            buffs: config.buffs,
        }
    }

    /// Sets the channels of one occupied cell; `code(k)` is its k-th code.
    fn write(&self, code: impl Fn(usize) -> u8, cell: usize, out: &mut [f32]) {
        let mut set = |channel: usize| out[channel * self.cells + cell] = 1.0;
        set(code(0) as usize - 1);
        if code(1) == 1 {
            set(2);
        }
        set(Self::HP_BASE + code(2) as usize - 1);
        if self.has_shields {
            set(self.shield_base + code(3) as usize - 1);
        }
        if self.buffs && code(4) == 1 {
            set(self.buff_base);
        }
    }
}

/// The compact state with only the occupied pixels kept: replay memory's form. A battle
/// covers a few percent of the screen, so this is ~100x smaller than `CompactState`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct SparseState {
    pub size: usize,
    /// Occupied cells (`y * S + x`), ascending.
    pub cells: Box<[u32]>,
    /// `CODES` codes per occupied cell, in `cells` order.
    pub codes: Box<[u8]>,
}

impl SparseState {
    pub fn from_compact(state: &CompactState) -> Self {
        let cells_total = state.size * state.size;
        let occupied: Vec<u32> = (0..cells_total)
            .filter(|&c| state.codes[c] != 0)
            .map(|c| c as u32)
            .collect();
        let codes = occupied
            .iter()
            .flat_map(|&c| (0..CODES).map(move |k| state.codes[k * cells_total + c as usize]))
            .collect();
        Self {
            size: state.size,
            cells: occupied.into(),
            codes,
        }
    }

    pub fn to_compact(&self) -> CompactState {
        let cells_total = self.size * self.size;
        let mut codes = vec![0u8; CODES * cells_total];
        for (i, &cell) in self.cells.iter().enumerate() {
            for k in 0..CODES {
                codes[k * cells_total + cell as usize] = self.codes[i * CODES + k];
            }
        }
        CompactState {
            size: self.size,
            codes,
        }
    }

    /// Heap bytes held (what a replay memory pays per stored state).
    pub fn bytes(&self) -> usize {
        self.cells.len() * 4 + self.codes.len() + std::mem::size_of::<Self>()
    }

    /// Writes the network input into `out` (zeroed, `channels(config) * S * S` floats),
    /// touching only the occupied pixels; each channel's pixels in the order
    /// [`patch_position`] gives for `patch` (1: the screen's own order).
    pub fn write_tensor(&self, config: &FeatureConfig, patch: usize, out: &mut [f32]) {
        let layout = ChannelLayout::new(config, self.size * self.size, out.len());
        for (i, &cell) in self.cells.iter().enumerate() {
            let code = &self.codes[i * CODES..(i + 1) * CODES];
            layout.write(
                |k| code[k],
                patch_position(cell as usize, self.size, patch),
                out,
            );
        }
    }
}
