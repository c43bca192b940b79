//! The screenshot test: the viewer's drawing plugins render a fixed, seeded state into an
//! image (no window, no display: Mesa's lavapipe is enough) and the pixels at the screen
//! positions of known units must show their side's colour, the background elsewhere, and a
//! health bar that shrinks after damage; the HUD's lines say what is shown. Set
//! SKIRMISH_SCREENSHOT_DIR to keep the pictures.
//!
//! The driver test steps the driver's resources without rendering: a restarted episode
//! plays out as before and rewrites the same recording, which then replays as recorded.
#![cfg(feature = "viewer")]

mod common;

use bevy::app::App;
use bevy::color::Color;
use bevy::image::Image;
use bevy::math::Vec2;
use bevy::prelude::Text2d;

use skirmish::env::Env;
use skirmish::players::Scripted;
use skirmish::recording::{Recording, ScenarioSource};
use skirmish::scenario::UnitTypes;
use skirmish::sim::{Outcome, Side, Simulation, SimulationOptions, UnitState};
use skirmish::viewer::battlefield::{BAR_HEIGHT, health_bar};
use skirmish::viewer::driver::{HudMessages, ReplayCheck, ReplayInfo, Scoreboard};
use skirmish::viewer::hud::HudText;
use skirmish::viewer::layout::{FieldLayout, to_picture};
use skirmish::viewer::{Driver, DriverConfig, DriverMut, Offscreen, Pilot, palette, save_png};

fn close(got: Color, want: Color) -> bool {
    let (g, w) = (got.to_srgba(), want.to_srgba());
    (g.red - w.red).abs() < 0.04
        && (g.green - w.green).abs() < 0.04
        && (g.blue - w.blue).abs() < 0.04
}

fn pixel(image: &Image, at: Vec2) -> Color {
    let (x, y) = to_picture(at);
    image.get_color_at(x, y).unwrap()
}

/// Pixels of the health colour along the middle row of a unit's health bar.
fn health_pixels(image: &Image, layout: FieldLayout, unit: &UnitState) -> u32 {
    let centre = layout.to_window(unit.position);
    let (left, width) = health_bar(centre, unit.radius * layout.scale());
    let y = left.y + BAR_HEIGHT / 2.0;
    (0..width.ceil() as i32 + 4)
        .filter(|dx| {
            close(
                pixel(image, Vec2::new(left.x - 2.0 + *dx as f32 + 0.5, y)),
                palette::HEALTH,
            )
        })
        .count() as u32
}

/// The text of one HUD line as last drawn.
fn hud_line(view: &mut Offscreen, which: HudText) -> String {
    let world = view.app.world_mut();
    let mut lines = world.query::<(&HudText, &Text2d)>();
    lines
        .iter(world)
        .find(|(w, _)| **w == which)
        .map(|(_, text)| text.0.clone())
        .expect("the HUD has that line")
}

fn keep(image: &Image, name: &str) -> std::path::PathBuf {
    let dir = std::env::var_os("SKIRMISH_SCREENSHOT_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::env::temp_dir().join(format!("skirmish-viewer-{}", std::process::id()))
        });
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    save_png(image, &path).unwrap();
    eprintln!("screenshot: {}", path.display());
    path
}

#[test]
fn screenshot_shows_units_background_and_damage() {
    // A fixed state: one Marine a side, in range of each other, on 8m without the built-in
    // opponent; both idle, so they only shoot.
    let mut scenario = common::scenario("8m");
    scenario.time_limit = 20_000;
    let mut sim = Simulation::with_options(
        scenario.clone(),
        1,
        SimulationOptions {
            built_in_opponent: false,
        },
    );
    sim.clear_units();
    let marine = common::unit("Marine");
    sim.spawn_unit(&marine, Side::Player, Vec2::new(8.0, 8.0));
    sim.spawn_unit(&marine, Side::Enemy, Vec2::new(12.0, 8.0));
    let source = ScenarioSource {
        arg: "8m".into(),
        text: String::new(),
        scenario,
    };
    let mut config = DriverConfig::new(source, Pilot::Scripted(Scripted::Na.player(0)));
    config.env = Some(Env::from_simulation(sim));
    config.paused = true;
    let driver = Driver::new(config).unwrap();
    // bevy_render panics when no adapter exists: that alone is a skip, not a failure.
    let mut view = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        Offscreen::new(driver)
    })) {
        Ok(view) => view,
        Err(panic) => {
            let message = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("");
            if !message.contains("Unable to find a GPU") {
                std::panic::resume_unwind(panic);
            }
            common::skip_without_vulkan("screenshot_shows_units_background_and_damage", message);
            return;
        }
    };
    view.driver().show_next_frame();
    let before = view.capture().unwrap();
    let path = keep(&before, "viewer-before.png");
    assert!(path.exists());

    assert_eq!(
        hud_line(&mut view, HudText::Status),
        "8m  |  NA  |  episode 1"
    );
    assert_eq!(
        hud_line(&mut view, HudText::Score),
        "game time   0.0 s | reward +0.00 | score W 0 D 0 L 0 | speed 1x | PAUSED"
    );
    let driver = view.driver();
    let units = driver.shown().frame().units.clone();
    assert_eq!(units.len(), 2);
    let layout = driver.shown().layout();
    let (player, enemy) = (&units[0], &units[1]);
    assert_eq!((player.side, enemy.side), (Side::Player, Side::Enemy));
    let at = |u: &UnitState| layout.to_window(u.position);
    let got = pixel(&before, at(player));
    assert!(close(got, palette::PLAYER), "player centre: {got:?}");
    let got = pixel(&before, at(enemy));
    assert!(close(got, palette::ENEMY), "enemy centre: {got:?}");
    // Map floor between and below them, the camera's off-map band, the window background.
    for p in [Vec2::new(10.0, 6.0), Vec2::new(3.0, 12.0)] {
        let got = pixel(&before, layout.to_window(p));
        assert!(close(got, palette::MAP), "map at {p}: {got:?}");
    }
    let off_map = layout.to_window(Vec2::new(11.0, -2.0));
    assert!(
        close(pixel(&before, off_map), palette::OFF_MAP),
        "off the map: {:?}",
        pixel(&before, off_map)
    );
    assert!(
        close(before.get_color_at(2, 2).unwrap(), palette::BACKGROUND),
        "window corner"
    );
    let full = health_pixels(&before, layout, enemy);
    let (_, width) = health_bar(at(enemy), enemy.radius * layout.scale());
    assert!(
        full as f32 >= width - 1.0,
        "a full bar: {full} of {width} pixels"
    );

    // Three agent steps (24 game loops): both have fired.
    for _ in 0..3 {
        view.driver().play_step();
    }
    let after = view.capture().unwrap();
    keep(&after, "viewer-after.png");
    let score = hud_line(&mut view, HudText::Score);
    assert!(
        score.starts_with("game time   1.1 s | reward ")
            && score.ends_with(" | score W 0 D 0 L 0 | speed 1x | PAUSED"),
        "{score}"
    );
    let driver = view.driver();
    let hurt = driver
        .shown()
        .frame()
        .units
        .iter()
        .find(|u| u.side == Side::Enemy)
        .unwrap()
        .clone();
    assert!(
        hurt.health.current < hurt.health.max,
        "the enemy took damage"
    );
    assert_eq!(
        hurt.position, enemy.position,
        "idle units in range stand still"
    );
    let left = health_pixels(&after, layout, &hurt);
    let expected = width * hurt.health.current / hurt.health.max;
    assert!(left < full, "the bar shrinks: {left} < {full}");
    assert!(
        (left as f32 - expected).abs() <= 2.0,
        "bar {left} px for {expected} px of health"
    );
    assert!(close(pixel(&after, at(&hurt)), palette::ENEMY));
}

/// The driver's resources in an app of their own: stepped by hand, nothing rendered.
fn headless(config: DriverConfig) -> App {
    let mut app = App::new();
    Driver::new(config).unwrap().insert_into(app.world_mut());
    app
}

/// Plays agent steps until an episode's last frame is shown.
fn play_episode(app: &mut App) -> Outcome {
    for _ in 0..10_000 {
        DriverMut::new(app.world_mut()).play_step();
        if let Some(outcome) = app.world().resource::<Scoreboard>().last_outcome() {
            return outcome;
        }
    }
    panic!("no episode ended in 10000 agent steps");
}

fn tally(app: &App) -> [u32; 3] {
    let tally = app.world().resource::<Scoreboard>().tally();
    [tally.wins, tally.draws, tally.losses]
}

#[test]
fn restart_and_replay_keep_the_recording() {
    let unit_types = UnitTypes::shipped();
    let source = ScenarioSource::load("8m", &unit_types).unwrap();
    let dir = std::env::temp_dir().join(format!("skirmish-driver-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("8m.json");
    let mut config = DriverConfig::new(source, Pilot::Scripted(Scripted::Awn.player(0)));
    config.record = Some(path.clone());
    let mut app = headless(config);

    let first = play_episode(&mut app);
    let recorded = std::fs::read(&path).unwrap();
    assert_eq!(tally(&app).iter().sum::<u32>(), 1);
    assert_eq!(app.world().resource::<Scoreboard>().episode(), 1);

    // Between episodes, R plays the one just shown again: it is taken off the score, ends
    // the same way and is written again byte for byte.
    DriverMut::new(app.world_mut()).restart();
    assert_eq!(tally(&app), [0, 0, 0]);
    assert_eq!(app.world().resource::<Scoreboard>().episode(), 1);
    assert_eq!(play_episode(&mut app), first);
    assert_eq!(tally(&app).iter().sum::<u32>(), 1);
    assert_eq!(std::fs::read(&path).unwrap(), recorded);

    let recording = Recording::load(&path).unwrap();
    let verified = recording.verify(&path, &unit_types).unwrap();
    assert_eq!(verified.episodes.len(), 1);
    let mut source = ScenarioSource::load(&recording.scenario, &unit_types).unwrap();
    source.scenario = verified.scenario.clone();
    let mut config = DriverConfig::new(source, Pilot::Replay(verified.actions));
    config.seed = recording.seed;
    config.replay = Some(ReplayInfo {
        file: path.clone(),
        expected: verified.episodes,
    });
    let mut replay = headless(config);
    assert_eq!(play_episode(&mut replay), first);
    DriverMut::new(replay.world_mut()).play_step();
    assert!(replay.world().resource::<ReplayCheck>().finished());
    assert_eq!(replay.world().resource::<HudMessages>().error(), None);
    std::fs::remove_dir_all(&dir).unwrap();
}
