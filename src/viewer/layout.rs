//! Where things go in the window. Bevy's 2D camera puts (0, 0) at the window's centre with
//! y up, one unit per pixel (the window's scale factor is fixed at 1).

use bevy::math::Vec2;

use crate::env::Camera;

pub const WIDTH: f32 = 1280.0;
pub const HEIGHT: f32 = 800.0;

/// The battlefield: the agent's camera square (what its screen covers), left of the panel.
pub const FIELD_SIDE: f32 = 700.0;
pub const FIELD_MIN: Vec2 = Vec2::new(-630.0, -365.0);

/// The side panel's left edge and the size of its small images.
pub const PANEL_LEFT: f32 = 100.0;
pub const TILE: f32 = 120.0;
pub const TILE_STEP: f32 = 132.0;
pub const TILE_ROW: f32 = 148.0;
pub const PANEL_TOP: f32 = 368.0;

/// Maps the simulation's world (and the agent's screen pixels) onto the battlefield square.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldLayout {
    pub camera: Camera,
}

impl FieldLayout {
    pub fn new(camera: Camera) -> Self {
        Self { camera }
    }

    /// Window pixels per world unit.
    pub fn scale(&self) -> f32 {
        FIELD_SIDE / self.camera.width
    }

    pub fn centre(&self) -> Vec2 {
        FIELD_MIN + Vec2::splat(FIELD_SIDE / 2.0)
    }

    /// A world point in window coordinates (origin at the centre, y up).
    pub fn to_window(&self, world: Vec2) -> Vec2 {
        self.centre() + (world - self.camera.centre) * self.scale()
    }

    /// The window position of the centre of the agent's screen pixel (x, y).
    pub fn screen_pixel(&self, x: usize, y: usize) -> Vec2 {
        self.to_window(self.camera.pixel_centre(x, y))
    }
}

/// A window position as (column, row) of a captured picture (origin top-left).
pub fn to_picture(p: Vec2) -> (u32, u32) {
    (
        (p.x + WIDTH / 2.0).floor() as u32,
        (HEIGHT / 2.0 - p.y).floor() as u32,
    )
}
