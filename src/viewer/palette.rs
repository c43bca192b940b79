//! The viewer's colours, shared by the battlefield, the panel and the tests.

use bevy::color::Color;

use crate::sim::Side;

pub const BACKGROUND: Color = Color::srgb(0.07, 0.08, 0.10);
/// Inside the agent's camera, off the map.
pub const OFF_MAP: Color = Color::srgb(0.11, 0.12, 0.14);
pub const MAP: Color = Color::srgb(0.20, 0.22, 0.25);
pub const PLAYER: Color = Color::srgb(0.20, 0.55, 1.00);
pub const ENEMY: Color = Color::srgb(1.00, 0.32, 0.25);
pub const HEALTH: Color = Color::srgb(0.30, 0.90, 0.30);
pub const SHIELDS: Color = Color::srgb(0.40, 0.85, 1.00);
pub const BAR_BACK: Color = Color::srgb(0.02, 0.02, 0.02);
pub const SELECTED: Color = Color::srgb(0.60, 1.00, 0.55);
pub const PLAYER_FIRE: Color = Color::srgb(1.00, 0.95, 0.45);
pub const ENEMY_FIRE: Color = Color::srgb(1.00, 0.60, 0.20);
pub const MOVE_TARGET: Color = Color::srgb(0.55, 1.00, 0.55);
pub const ATTACK_TARGET: Color = Color::srgb(1.00, 0.55, 0.30);
pub const CHOSEN: Color = Color::srgb(1.00, 1.00, 1.00);

pub fn side_colour(side: Side) -> Color {
    match side {
        Side::Player => PLAYER,
        Side::Enemy => ENEMY,
    }
}

pub fn fire_colour(side: Side) -> Color {
    match side {
        Side::Player => PLAYER_FIRE,
        Side::Enemy => ENEMY_FIRE,
    }
}
