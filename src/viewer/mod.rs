//! The windowed viewer (feature `viewer`): `watch` a scripted player or a trained model
//! play, or `replay` a recorded file, with the agent's observation and Q values beside
//! the battlefield.
//!
//! The viewer is a Bevy app of its own (rendering, input, text) that holds an
//! [`Env`](crate::env::Env) in a resource: the simulation inside it is the very same one
//! headless runs use (its own `World`, built from `SimulationPlugins`), stepped by the
//! [`driver`] and only read for display. One plugin per concern:
//!
//! - [`driver`]: steps the environment and the [`Pilot`] at the chosen speed, episodes one
//!   after another, score, recording, restart, hot reload of the scenario file.
//! - [`controls`]: the keyboard.
//! - [`battlefield`]: units, bars, rings, weapon fire, order targets, the Q heat map.
//! - [`hud`]: scenario, episode, time, reward, score, messages, the help line.
//! - [`panel`]: the network input channels and the Q values, as the agent receives them.
//!
//! The [`pilot`] is who plays the player's side (a scripted player, a model, a recording);
//! the [`palette`] holds the colours the battlefield, the panel and the tests share.

pub mod battlefield;
pub mod controls;
pub mod driver;
pub mod hud;
pub mod layout;
pub mod palette;
pub mod panel;
pub mod pilot;

use std::sync::{Arc, Mutex};

use bevy::app::PluginsState;
use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::{ExitCondition, WindowResolution};

pub use driver::{Driver, DriverConfig, DriverMut, PlaybackSpeed};
pub use pilot::Pilot;

/// Every plugin of the viewer on top of Bevy's rendering ones.
pub struct ViewerPlugins;

impl PluginGroup for ViewerPlugins {
    fn build(self) -> bevy::app::PluginGroupBuilder {
        bevy::app::PluginGroupBuilder::start::<Self>()
            .add(driver::DriverPlugin)
            .add(controls::ControlsPlugin)
            .add(battlefield::BattlefieldPlugin)
            .add(hud::HudPlugin)
            .add(panel::PanelPlugin)
    }
}

/// Opens the window and runs until the user quits (or the driver's limits are reached).
pub fn run_window(driver: Driver) -> anyhow::Result<()> {
    let title = format!("skirmish: {}", driver.title());
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins.set(WindowPlugin {
            primary_window: Some(Window {
                title,
                resolution: WindowResolution::new(layout::WIDTH as u32, layout::HEIGHT as u32)
                    .with_scale_factor_override(1.0),
                resizable: false,
                ..default()
            }),
            ..default()
        }),
    )
    .insert_resource(ClearColor(palette::BACKGROUND));
    driver.insert_into(app.world_mut());
    app.add_plugins(ViewerPlugins)
        .add_systems(Startup, |mut commands: Commands| {
            commands.spawn(Camera2d);
        });
    app.run();
    Ok(())
}

/// The viewer rendering into an image instead of a window (no display needed): for the
/// screenshot test and for writing pictures of a state.
pub struct Offscreen {
    pub app: App,
    target: Handle<Image>,
}

impl Offscreen {
    pub fn new(driver: Driver) -> Self {
        let mut app = App::new();
        app.add_plugins(
            DefaultPlugins
                .set(WindowPlugin {
                    primary_window: None,
                    exit_condition: ExitCondition::DontExit,
                    close_when_requested: false,
                    ..default()
                })
                .disable::<bevy::winit::WinitPlugin>()
                .disable::<bevy::log::LogPlugin>(),
        )
        .insert_resource(ClearColor(palette::BACKGROUND));
        driver.insert_into(app.world_mut());
        app.add_plugins(ViewerPlugins);
        // Wait for the renderer (adapter and device creation run as tasks), then build.
        while app.plugins_state() == PluginsState::Adding {
            bevy::tasks::tick_global_task_pools_on_main_thread();
        }
        app.finish();
        app.cleanup();
        let image = Image::new_target_texture(
            layout::WIDTH as u32,
            layout::HEIGHT as u32,
            bevy::render::render_resource::TextureFormat::Rgba8UnormSrgb,
            None,
        );
        let target = app.world_mut().resource_mut::<Assets<Image>>().add(image);
        app.world_mut().spawn((
            Camera2d,
            bevy::camera::RenderTarget::Image(target.clone().into()),
        ));
        Self { app, target }
    }

    /// Steps the driver by hand (the app is not running) and reads what it shows.
    pub fn driver(&mut self) -> DriverMut<'_> {
        DriverMut::new(self.app.world_mut())
    }

    /// Renders the current state and returns the picture (`WIDTH` x `HEIGHT`).
    pub fn capture(&mut self) -> anyhow::Result<Image> {
        // A few frames first: text layout and image uploads settle over one or two.
        for _ in 0..3 {
            self.app.update();
        }
        let captured: Arc<Mutex<Option<Image>>> = Arc::default();
        let slot = captured.clone();
        self.app
            .world_mut()
            .spawn(Screenshot::image(self.target.clone()))
            .observe(move |shot: On<ScreenshotCaptured>| {
                *slot.lock().expect("the screenshot slot") = Some(shot.image.clone());
            });
        for _ in 0..200 {
            self.app.update();
            if let Some(image) = captured.lock().expect("the screenshot slot").take() {
                return Ok(image);
            }
        }
        anyhow::bail!("the renderer produced no screenshot in 200 frames")
    }
}

/// Writes a captured picture as PNG.
pub fn save_png(image: &Image, path: &std::path::Path) -> anyhow::Result<()> {
    let dynamic = image
        .clone()
        .try_into_dynamic()
        .map_err(|e| anyhow::anyhow!("the screenshot is not a plain image: {e}"))?;
    dynamic
        .to_rgb8()
        .save(path)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
}
