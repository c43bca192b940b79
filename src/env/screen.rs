//! The screen: PySC2's camera mapping and the rasterised feature layers.

use bevy::math::Vec2;

use crate::scenario::Scenario;
use crate::sim::{Side, UnitState};

/// PySC2's `feature_screen` layers, in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Layer {
    /// 0 none, 1 self, 4 enemy (PySC2's values).
    PlayerRelative,
    Selected,
    UnitHitPoints,
    /// 0-255.
    UnitHitPointsRatio,
    UnitShields,
    UnitShieldsRatio,
    /// SC2 unit type id.
    UnitType,
    Buffs,
}

impl Layer {
    pub const ALL: [Layer; 8] = [
        Layer::PlayerRelative,
        Layer::Selected,
        Layer::UnitHitPoints,
        Layer::UnitHitPointsRatio,
        Layer::UnitShields,
        Layer::UnitShieldsRatio,
        Layer::UnitType,
        Layer::Buffs,
    ];

    /// PySC2's name of the layer (`features.SCREEN_FEATURES`).
    pub fn name(self) -> &'static str {
        match self {
            Layer::PlayerRelative => "player_relative",
            Layer::Selected => "selected",
            Layer::UnitHitPoints => "unit_hit_points",
            Layer::UnitHitPointsRatio => "unit_hit_points_ratio",
            Layer::UnitShields => "unit_shields",
            Layer::UnitShieldsRatio => "unit_shields_ratio",
            Layer::UnitType => "unit_type",
            Layer::Buffs => "buffs",
        }
    }
}

pub const PLAYER_SELF: u16 = 1;
pub const PLAYER_ENEMY: u16 = 4;

/// A square view `width` world units wide around the scenario's camera centre (the map's
/// centre plus its `camera_offset`), `size` pixels a side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub centre: Vec2,
    pub width: f32,
    pub size: usize,
}

impl Camera {
    pub fn of(scenario: &Scenario) -> Self {
        Self {
            centre: scenario.camera_centre(),
            width: scenario.camera_width,
            size: scenario.screen_size as usize,
        }
    }

    fn pixels_per_unit(&self) -> f32 {
        self.size as f32 / self.width
    }

    /// `px = floor((x - cx) * S / W + S / 2)`, `py = floor((cy - y) * S / W + S / 2)`:
    /// the y axis flips (row 0 is the top).
    pub fn world_to_pixel(&self, p: Vec2) -> (i32, i32) {
        let k = self.pixels_per_unit();
        let half = self.size as f32 / 2.0;
        (
            ((p.x - self.centre.x) * k + half).floor() as i32,
            ((self.centre.y - p.y) * k + half).floor() as i32,
        )
    }

    /// The world point at the centre of a pixel.
    pub fn pixel_centre(&self, x: usize, y: usize) -> Vec2 {
        let k = self.pixels_per_unit();
        let half = self.size as f32 / 2.0;
        Vec2::new(
            self.centre.x + (x as f32 + 0.5 - half) / k,
            self.centre.y - (y as f32 + 0.5 - half) / k,
        )
    }

    pub fn on_screen(&self, x: i64, y: i64) -> bool {
        (0..self.size as i64).contains(&x) && (0..self.size as i64).contains(&y)
    }
}

/// Which unit each pixel shows (index into the observation's unit list), built by the
/// rasteriser: a unit covers every pixel whose centre lies inside its circle, and always
/// the pixel holding its centre; where units overlap, the nearest centre wins. Clicks
/// are resolved with this very map.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelMap {
    pub size: usize,
    owner: Vec<u16>,
    /// The cells some unit covers (a cell may appear more than once).
    covered: Vec<u32>,
}

pub const NO_UNIT: u16 = u16::MAX;

impl PixelMap {
    /// A map with no unit on it.
    pub fn empty(size: usize) -> Self {
        Self {
            size,
            owner: vec![NO_UNIT; size * size],
            covered: Vec::new(),
        }
    }

    pub fn rasterise(camera: &Camera, units: &[UnitState]) -> Self {
        let mut map = Self::empty(camera.size);
        map.redraw(camera, units);
        map
    }

    /// Rasterises `units` into this map again (same camera), resetting only the cells
    /// the last drawing covered: an environment redraws every step, and a battle covers
    /// a few percent of the screen.
    pub fn redraw(&mut self, camera: &Camera, units: &[UnitState]) {
        let size = camera.size;
        assert_eq!(
            self.size, size,
            "a pixel map is redrawn with its own camera"
        );
        for &cell in &self.covered {
            self.owner[cell as usize] = NO_UNIT;
        }
        self.covered.clear();
        let k = camera.size as f32 / camera.width;
        for (i, unit) in units.iter().enumerate() {
            let (cx, cy) = camera.world_to_pixel(unit.position);
            let reach = (unit.radius * k).ceil() as i32 + 1;
            let r2 = unit.radius * unit.radius;
            for y in (cy - reach).max(0)..=(cy + reach).min(size as i32 - 1) {
                for x in (cx - reach).max(0)..=(cx + reach).min(size as i32 - 1) {
                    let centre = camera.pixel_centre(x as usize, y as usize);
                    let d2 = centre.distance_squared(unit.position);
                    let covers = d2 <= r2 || (x, y) == (cx, cy);
                    let cell = y as usize * size + x as usize;
                    // The nearest centre wins: the owner's distance is computed again
                    // (the same expression, so the same value) rather than stored.
                    let best = match self.owner[cell] {
                        NO_UNIT => f32::INFINITY,
                        owner => centre.distance_squared(units[owner as usize].position),
                    };
                    if covers && d2 < best {
                        self.owner[cell] = i as u16;
                        self.covered.push(cell as u32);
                    }
                }
            }
        }
    }

    /// The unit (index) shown at pixel (x, y).
    pub fn unit_at(&self, x: usize, y: usize) -> Option<usize> {
        let o = self.owner[y * self.size + x];
        (o != NO_UNIT).then_some(o as usize)
    }

    /// Every covered cell (some more than once).
    pub fn covered_cells(&self) -> impl Iterator<Item = usize> + '_ {
        self.covered.iter().map(|&c| c as usize)
    }

    /// (cell, unit index) for every covered cell.
    fn covered(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.covered
            .iter()
            .map(|&c| (c as usize, self.owner[c as usize] as usize))
    }
}

/// The layers (layer-major, row-major `(y, x)`) of the pixel map.
pub fn feature_layers(map: &PixelMap, units: &[UnitState]) -> Vec<u16> {
    let mut layers = vec![0u16; Layer::ALL.len() * map.size * map.size];
    draw_feature_layers(map, units, &mut layers);
    layers
}

/// Writes the units' values into the cells `map` covers (the others are left alone).
pub(super) fn draw_feature_layers(map: &PixelMap, units: &[UnitState], layers: &mut [u16]) {
    let cells = map.size * map.size;
    for (cell, owner) in map.covered() {
        let u = &units[owner];
        let ratio = |v: f32, max: f32| {
            if max > 0.0 {
                (v / max * 255.0).round().clamp(0.0, 255.0) as u16
            } else {
                0
            }
        };
        let values = [
            if u.side == Side::Player {
                PLAYER_SELF
            } else {
                PLAYER_ENEMY
            },
            u16::from(u.selected),
            display_points(u.health.current),
            ratio(u.health.current, u.health.max),
            display_points(u.shields.current),
            ratio(u.shields.current, u.shields.max),
            u.unit_type.sc2_id,
            0, // no buffs are modelled
        ];
        for (layer, value) in values.into_iter().enumerate() {
            layers[layer * cells + cell] = value;
        }
    }
}

/// Zeroes, in every layer, the cells `map` covers: with [`draw_feature_layers`] after a
/// [`PixelMap::redraw`], layers are redrawn at the cost of the units' pixels alone.
pub(super) fn clear_feature_layers(map: &PixelMap, layers: &mut [u16]) {
    let cells = map.size * map.size;
    for (cell, _) in map.covered() {
        for layer in 0..Layer::ALL.len() {
            layers[layer * cells + cell] = 0;
        }
    }
}

/// Hit or shield points as SC2 shows them: whole numbers, a living unit never at 0.
pub fn display_points(v: f32) -> u16 {
    v.max(0.0).ceil().min(u16::MAX as f32) as u16
}
