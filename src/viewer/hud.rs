//! The HUD: scenario, player, episode, game time, reward so far, running score, speed,
//! messages (hot reload, replay checks, errors) and the help line.

use std::time::Instant;

use bevy::prelude::*;
use bevy::sprite::Anchor;
use bevy::text::FontSize;

use super::controls::HELP;
use super::driver::{Driver, ViewerSet};
use super::layout::{FIELD_MIN, HEIGHT};
use crate::sim::GAME_LOOPS_PER_SECOND;

#[derive(Component)]
pub enum HudText {
    Status,
    Score,
    Message,
    Help,
}

pub struct HudPlugin;

impl Plugin for HudPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Startup, spawn)
            .add_systems(Update, update.in_set(ViewerSet::Draw));
    }
}

pub fn text_font(size: f32) -> TextFont {
    TextFont {
        font_size: FontSize::Px(size),
        ..default()
    }
}

fn spawn(mut commands: Commands) {
    let left = FIELD_MIN.x;
    let top = HEIGHT / 2.0 - 8.0;
    for (which, y, size, colour) in [
        (HudText::Status, top, 16.0, Color::srgb(0.92, 0.93, 0.95)),
        (
            HudText::Score,
            top - 20.0,
            16.0,
            Color::srgb(0.92, 0.93, 0.95),
        ),
        (
            HudText::Message,
            top - 40.0,
            14.0,
            Color::srgb(1.0, 0.85, 0.4),
        ),
        (
            HudText::Help,
            FIELD_MIN.y - 8.0,
            14.0,
            Color::srgb(0.65, 0.68, 0.72),
        ),
    ] {
        commands.spawn((
            which,
            Text2d::new(""),
            text_font(size),
            TextColor(colour),
            Anchor::TOP_LEFT,
            Transform::from_xyz(left, y, 10.0),
        ));
    }
}

fn update(driver: Res<Driver>, mut texts: Query<(&HudText, &mut Text2d, &mut TextColor)>) {
    let d = &*driver;
    let seconds = d.shown.game_loop as f32 / GAME_LOOPS_PER_SECOND;
    let [w, dr, l] = d.score;
    // Two lines that stay left of the side panel even with a long run name.
    let status = format!(
        "{}  |  {}  |  episode {}",
        d.played.name,
        d.agent_name(),
        d.episode,
    );
    let mut score = format!(
        "game time {seconds:5.1} s | reward {:+.2} | score W {w} D {dr} L {l} | speed {}",
        d.reward,
        d.speed.label()
    );
    if d.paused {
        score += " | PAUSED";
    }
    if let Some(o) = d.last_outcome {
        score += &format!(" | {o:?}!");
    }
    let (warn, note) = (Color::srgb(1.0, 0.35, 0.3), Color::srgb(1.0, 0.85, 0.4));
    for (which, mut text, mut colour) in &mut texts {
        let (line, want) = match which {
            HudText::Status => (status.clone(), colour.0),
            HudText::Score => (score.clone(), colour.0),
            HudText::Message => {
                if let Some(e) = &d.error {
                    (format!("error: {e}"), warn)
                } else if let Some(e) = &d.reload_error {
                    (format!("scenario not reloaded: {e}"), warn)
                } else {
                    let line = match &d.message {
                        Some((m, until)) if *until > Instant::now() => m.clone(),
                        _ if d.finished => {
                            "replay finished (R replays the last episode, Q quits)".into()
                        }
                        _ => String::new(),
                    };
                    (line, note)
                }
            }
            HudText::Help => (HELP.to_string(), colour.0),
        };
        if text.0 != line {
            text.0 = line;
        }
        if colour.0 != want {
            colour.0 = want;
        }
    }
}
