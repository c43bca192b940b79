//! The HUD: scenario, player, episode, game time, reward so far, running score, speed,
//! messages (hot reload, replay checks, errors) and the help line.

use bevy::prelude::*;
use bevy::sprite::Anchor;
use bevy::text::FontSize;

use super::controls::HELP;
use super::driver::{
    Game, HotReload, HudMessages, PlaybackClock, ReplayCheck, Scoreboard, Shown, ViewerSet,
};
use super::layout::{FIELD_MIN, HEIGHT};
use crate::sim::GAME_LOOPS_PER_SECOND;

#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub enum HudText {
    Status,
    Score,
    Message,
    Help,
}

pub struct HudPlugin;

impl Plugin for HudPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Startup, spawn).add_systems(
            Update,
            (update_status, update_message).in_set(ViewerSet::Draw),
        );
    }
}

pub fn text_font(size: f32) -> TextFont {
    TextFont {
        font_size: FontSize::Px(size),
        ..default()
    }
}

/// Text with its top-left corner at `at`.
pub fn label(text: &str, size: f32, colour: Color, at: Vec3) -> impl Bundle {
    (
        Text2d::new(text),
        text_font(size),
        TextColor(colour),
        Anchor::TOP_LEFT,
        Transform::from_translation(at),
    )
}

fn spawn(mut commands: Commands) {
    let left = FIELD_MIN.x;
    let top = HEIGHT / 2.0 - 8.0;
    let (bright, note, dim) = (
        Color::srgb(0.92, 0.93, 0.95),
        Color::srgb(1.0, 0.85, 0.4),
        Color::srgb(0.65, 0.68, 0.72),
    );
    for (which, y, size, colour) in [
        (HudText::Status, top, 16.0, bright),
        (HudText::Score, top - 20.0, 16.0, bright),
        (HudText::Message, top - 40.0, 14.0, note),
        (HudText::Help, FIELD_MIN.y - 8.0, 14.0, dim),
    ] {
        let text = match which {
            HudText::Help => HELP,
            _ => "",
        };
        commands.spawn((label(text, size, colour, Vec3::new(left, y, 10.0)), which));
    }
}

fn update_status(
    game: Res<Game>,
    score: Res<Scoreboard>,
    clock: Res<PlaybackClock>,
    shown: Res<Shown>,
    mut texts: Query<(&HudText, &mut Text2d)>,
) {
    let seconds = shown.frame().game_loop as f32 / GAME_LOOPS_PER_SECOND;
    // Two lines that stay left of the side panel even with a long run name.
    let status = format!(
        "{}  |  {}  |  episode {}",
        game.scenario().name,
        game.pilot_name(),
        score.episode(),
    );
    let mut line = format!(
        "game time {seconds:5.1} s | reward {:+.2} | score W {} D {} L {} | speed {}",
        score.reward(),
        score.tally().wins,
        score.tally().draws,
        score.tally().losses,
        clock.speed().label()
    );
    if clock.paused() {
        line += " | PAUSED";
    }
    if let Some(o) = score.last_outcome() {
        line += &format!(" | {o:?}!");
    }
    for (which, mut text) in &mut texts {
        let want = match which {
            HudText::Status => &status,
            HudText::Score => &line,
            HudText::Message | HudText::Help => continue,
        };
        if text.0 != *want {
            text.0.clone_from(want);
        }
    }
}

fn update_message(
    messages: Res<HudMessages>,
    reload: Res<HotReload>,
    replay: Res<ReplayCheck>,
    mut texts: Query<(&HudText, &mut Text2d, &mut TextColor)>,
) {
    let (warn, note) = (Color::srgb(1.0, 0.35, 0.3), Color::srgb(1.0, 0.85, 0.4));
    let (line, want) = if let Some(e) = messages.error() {
        (format!("error: {e}"), warn)
    } else if let Some(e) = reload.error() {
        (format!("scenario not reloaded: {e}"), warn)
    } else if let Some(m) = messages.note() {
        (m.to_string(), note)
    } else if replay.finished() {
        (
            "replay finished (R replays the last episode, Q quits)".into(),
            note,
        )
    } else {
        (String::new(), note)
    };
    for (which, mut text, mut colour) in &mut texts {
        if !matches!(which, HudText::Message) {
            continue;
        }
        if text.0 != line {
            text.0.clone_from(&line);
        }
        if colour.0 != want {
            colour.0 = want;
        }
    }
}
