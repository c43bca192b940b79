//! The keyboard: pause, single step, speed, restart, heat map, quit.

use bevy::prelude::*;

use super::driver::{Driving, ViewerSet};

/// The help line the HUD shows.
pub const HELP: &str = "Space pause/resume   N or Right: one agent step (paused)   Up/+ faster   Down/- slower (1x..16x, max)   R restart episode   H heat map   Q/Esc quit";

/// Which Q map the battlefield shows under the units (models only).
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeatMap {
    #[default]
    Screen,
    Screen2,
    Off,
}

impl HeatMap {
    pub fn next(self) -> Self {
        match self {
            HeatMap::Screen => HeatMap::Screen2,
            HeatMap::Screen2 => HeatMap::Off,
            HeatMap::Off => HeatMap::Screen,
        }
    }

    /// Which screen Q map is on: 0 screen, 1 screen2.
    pub fn component(self) -> Option<usize> {
        match self {
            HeatMap::Screen => Some(0),
            HeatMap::Screen2 => Some(1),
            HeatMap::Off => None,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            HeatMap::Screen => "screen",
            HeatMap::Screen2 => "screen2",
            HeatMap::Off => "off",
        }
    }
}

pub struct ControlsPlugin;

impl Plugin for ControlsPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<HeatMap>()
            .add_systems(Update, keyboard.in_set(ViewerSet::Input));
    }
}

fn keyboard(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    mut driving: Driving,
    mut heat: ResMut<HeatMap>,
    mut exit: MessageWriter<AppExit>,
) {
    let Some(keys) = keys else { return };
    let pressed = |k: KeyCode| keys.just_pressed(k);
    if pressed(KeyCode::Space) {
        driving.clock().toggle_pause();
    }
    if (pressed(KeyCode::KeyN) || pressed(KeyCode::ArrowRight)) && driving.clock().paused() {
        driving.play_step();
    }
    if pressed(KeyCode::ArrowUp) || pressed(KeyCode::Equal) || pressed(KeyCode::NumpadAdd) {
        driving.clock().faster();
    }
    if pressed(KeyCode::ArrowDown) || pressed(KeyCode::Minus) || pressed(KeyCode::NumpadSubtract) {
        driving.clock().slower();
    }
    if pressed(KeyCode::KeyR) {
        driving.restart();
    }
    if pressed(KeyCode::KeyH) {
        *heat = heat.next();
    }
    if pressed(KeyCode::KeyQ) || pressed(KeyCode::Escape) {
        exit.write(AppExit::Success);
    }
}
