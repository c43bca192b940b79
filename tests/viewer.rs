//! The screenshot test: the viewer's drawing plugins render a fixed, seeded state into an
//! image (no window, no display: Mesa's lavapipe is enough) and the pixels at the screen
//! positions of known units must show their side's colour, the background elsewhere, and a
//! health bar that shrinks after damage. Set SKIRMISH_SCREENSHOT_DIR to keep the pictures.
#![cfg(feature = "viewer")]

mod common;

use bevy::color::Color;
use bevy::image::Image;
use bevy::math::Vec2;

use skirmish::env::Env;
use skirmish::players::Scripted;
use skirmish::recording::ScenarioSource;
use skirmish::sim::{Side, Simulation, SimulationOptions, UnitState};
use skirmish::viewer::battlefield::{BAR_HEIGHT, health_bar, palette};
use skirmish::viewer::layout::to_picture;
use skirmish::viewer::{Agent, Driver, DriverConfig, Offscreen, save_png};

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
fn health_pixels(image: &Image, driver: &Driver, unit: &UnitState) -> u32 {
    let layout = driver.layout;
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
    scenario.time_limit_s = 600.0;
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
    let mut config = DriverConfig::new(source, Agent::Scripted(Scripted::Na.player(0)));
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

    let driver = view.driver();
    let units = driver.shown.units.clone();
    assert_eq!(units.len(), 2);
    let layout = driver.layout;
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
    let full = health_pixels(&before, &driver, enemy);
    let (_, width) = health_bar(at(enemy), enemy.radius * layout.scale());
    assert!(
        full as f32 >= width - 1.0,
        "a full bar: {full} of {width} pixels"
    );
    drop(driver);

    // Three agent steps (24 game loops): both have fired.
    for _ in 0..3 {
        view.driver().play_step();
    }
    let after = view.capture().unwrap();
    keep(&after, "viewer-after.png");
    let driver = view.driver();
    let hurt = driver
        .shown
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
    let left = health_pixels(&after, &driver, &hurt);
    let expected = width * hurt.health.current / hurt.health.max;
    assert!(left < full, "the bar shrinks: {left} < {full}");
    assert!(
        (left as f32 - expected).abs() <= 2.0,
        "bar {left} px for {expected} px of health"
    );
    assert!(close(pixel(&after, at(&hurt)), palette::ENEMY));
}
