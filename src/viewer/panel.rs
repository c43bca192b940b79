//! The side panel: the observation exactly as the agent receives it (the network input
//! channels: player_relative split into self / enemy, selected, the hit-point categories,
//! the shield categories when the scenario has them) as small images, and for a model its
//! Q values: the screen and screen2 maps and the function values with the choice.

use bevy::asset::RenderAssetUsages;
use bevy::image::ImageSampler;
use bevy::prelude::*;
use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat};
use bevy::sprite::Anchor;

use super::controls::HeatMap;
use super::driver::{Shown, StepView, ViewerSet};
use super::hud::label;
use super::layout::{HEIGHT, PANEL_LEFT, PANEL_TOP, TILE, TILE_ROW, TILE_STEP};
use super::palette;
use crate::agent::action::{FUNCTION, SCREEN, SCREEN2};
use crate::env::FunctionId;

/// The channel tiles shown (4 columns x 3 rows).
pub const TILES: usize = 12;

/// The panel's images: one per input channel, and the two screen Q maps.
#[derive(Resource)]
pub struct PanelImages {
    pub channels: Vec<Handle<Image>>,
    pub q: [Handle<Image>; 2],
}

#[derive(Component)]
struct ChannelTile(usize);

#[derive(Component)]
enum PanelText {
    Title,
    Label(usize),
    QLabel(usize),
    Functions,
}

pub struct PanelPlugin;

impl Plugin for PanelPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Startup, spawn)
            .add_systems(Update, (update_images, update_text).in_set(ViewerSet::Draw));
    }
}

fn blank() -> Image {
    picture(1, vec![30, 32, 36, 255])
}

/// A `size` x `size` sRGB image from its pixels, row by row.
pub fn square_image(size: u32, rgba: Vec<u8>, usage: RenderAssetUsages) -> Image {
    Image::new(
        Extent3d {
            width: size,
            height: size,
            depth_or_array_layers: 1,
        },
        TextureDimension::D2,
        rgba,
        TextureFormat::Rgba8UnormSrgb,
        usage,
    )
}

/// A small picture shown large: its pixels stay sharp squares.
fn picture(size: usize, rgba: Vec<u8>) -> Image {
    let mut image = square_image(size as u32, rgba, RenderAssetUsages::default());
    image.sampler = ImageSampler::nearest();
    image
}

/// Top-left corner of tile (row, column).
fn tile_top_left(row: usize, column: usize) -> Vec2 {
    Vec2::new(
        PANEL_LEFT + column as f32 * TILE_STEP,
        PANEL_TOP - row as f32 * TILE_ROW,
    )
}

fn spawn(mut commands: Commands, mut images: ResMut<Assets<Image>>) {
    let channels: Vec<Handle<Image>> = (0..TILES).map(|_| images.add(blank())).collect();
    let q = [images.add(blank()), images.add(blank())];
    let caption = |commands: &mut Commands, text: PanelText, at: Vec2, size: f32| {
        let colour = Color::srgb(0.85, 0.87, 0.9);
        commands.spawn((text, label("", size, colour, at.extend(10.0))));
    };
    caption(
        &mut commands,
        PanelText::Title,
        Vec2::new(PANEL_LEFT, HEIGHT / 2.0 - 8.0),
        15.0,
    );
    let tile = |commands: &mut Commands, image: Handle<Image>, top_left: Vec2| {
        commands
            .spawn((
                Sprite {
                    image,
                    custom_size: Some(Vec2::splat(TILE)),
                    ..default()
                },
                Anchor::TOP_LEFT,
                Transform::from_translation((top_left - Vec2::new(0.0, 17.0)).extend(1.0)),
                Visibility::Hidden,
            ))
            .id()
    };
    for (i, handle) in channels.iter().enumerate() {
        let at = tile_top_left(i / 4, i % 4);
        let id = tile(&mut commands, handle.clone(), at);
        commands.entity(id).insert(ChannelTile(i));
        caption(&mut commands, PanelText::Label(i), at, 13.0);
    }
    for (i, handle) in q.iter().enumerate() {
        let at = tile_top_left(3, 2 + i);
        let id = tile(&mut commands, handle.clone(), at);
        commands.entity(id).insert(ChannelTile(TILES + i));
        caption(&mut commands, PanelText::QLabel(i), at, 13.0);
    }
    caption(
        &mut commands,
        PanelText::Functions,
        tile_top_left(3, 0),
        13.0,
    );
    commands.insert_resource(PanelImages { channels, q });
}

fn channel_colour(name: &str) -> [u8; 4] {
    let c = if name == "self" {
        palette::PLAYER
    } else if name == "enemy" {
        palette::ENEMY
    } else if name == "selected" {
        palette::SELECTED
    } else if name.starts_with("hp") {
        palette::HEALTH
    } else if name.starts_with("shields") {
        palette::SHIELDS
    } else {
        Color::srgb(0.8, 0.5, 1.0)
    };
    c.to_srgba().to_u8_array()
}

/// Low Q dark blue, through magenta, to high Q yellow.
pub fn heat_colour(t: f32) -> [u8; 4] {
    let stops = [
        Vec3::new(0.05, 0.04, 0.30),
        Vec3::new(0.70, 0.15, 0.50),
        Vec3::new(1.00, 0.90, 0.30),
    ];
    let t = t.clamp(0.0, 1.0) * 2.0;
    let (a, b, f) = if t < 1.0 {
        (stops[0], stops[1], t)
    } else {
        (stops[1], stops[2], t - 1.0)
    };
    let v = a.lerp(b, f) * 255.0;
    [v.x as u8, v.y as u8, v.z as u8, 255]
}

fn heat_picture(size: usize, q: &[f32]) -> Image {
    let (lo, hi) = q
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let span = (hi - lo).max(1e-6);
    picture(
        size,
        q.iter()
            .flat_map(|&v| heat_colour((v - lo) / span))
            .collect(),
    )
}

fn update_images(
    shown: Res<Shown>,
    panel: Option<Res<PanelImages>>,
    mut images: ResMut<Assets<Image>>,
    mut tiles: Query<(&ChannelTile, &mut Visibility)>,
    mut drawn: Local<u64>,
) {
    let Some(panel) = panel else { return };
    if shown.view_generation() == *drawn {
        return;
    }
    *drawn = shown.view_generation();
    let Some(view) = shown.view() else { return };
    let size = view.observation.size;
    let cells = size * size;
    let shown = view.channel_names.len().min(TILES);
    for (c, handle) in panel.channels.iter().enumerate().take(shown) {
        let on = channel_colour(&view.channel_names[c]);
        let plane = &view.input[c * cells..(c + 1) * cells];
        let rgba = plane
            .iter()
            .flat_map(|&v| if v > 0.5 { on } else { [30, 32, 36, 255] })
            .collect();
        let _ = images.insert(handle, picture(size, rgba));
    }
    if let Some(q) = &view.choice.q {
        for (i, component) in [SCREEN, SCREEN2].into_iter().enumerate() {
            let _ = images.insert(&panel.q[i], heat_picture(size, &q[component]));
        }
    }
    for (tile, mut visibility) in &mut tiles {
        let visible = if tile.0 < TILES {
            tile.0 < shown
        } else {
            view.choice.q.is_some()
        };
        *visibility = if visible {
            Visibility::Inherited
        } else {
            Visibility::Hidden
        };
    }
}

fn update_text(shown: Res<Shown>, heat: Res<HeatMap>, mut texts: Query<(&PanelText, &mut Text2d)>) {
    let view = shown.view();
    for (which, mut text) in &mut texts {
        let line = match (which, view) {
            (PanelText::Title, Some(v)) => format!(
                "The agent's observation: network input, {} channels of {}x{}",
                v.channel_names.len(),
                v.observation.size,
                v.observation.size
            ),
            (PanelText::Title, None) => {
                "The agent's observation appears with its first step".into()
            }
            (PanelText::Label(i), Some(v)) => v.channel_names.get(*i).cloned().unwrap_or_default(),
            (PanelText::QLabel(i), Some(v)) if v.choice.q.is_some() => {
                let on = matches!((*heat, i), (HeatMap::Screen, 0) | (HeatMap::Screen2, 1));
                format!(
                    "Q {}{}",
                    if *i == 0 { "screen" } else { "screen2" },
                    if on { " (on map)" } else { "" }
                )
            }
            (PanelText::Functions, Some(v)) => functions_text(v),
            _ => String::new(),
        };
        if text.0 != line {
            text.0 = line;
        }
    }
}

fn functions_text(view: &StepView) -> String {
    let a = view.choice.action;
    let mut out = String::new();
    let points: Vec<String> = a
        .points
        .iter()
        .flatten()
        .map(|p| format!("({}, {})", p.x, p.y))
        .collect();
    out += &format!("action: {} {}\n", a.function.name(), points.join(" "));
    match &view.choice.q {
        Some(q) => {
            out += "Q of each function:\n";
            for (i, f) in FunctionId::ALL.iter().enumerate() {
                let available = view.observation.is_available(*f);
                out += &format!(
                    "{} {:<14}{:>8.3}{}\n",
                    if *f == a.function { ">" } else { " " },
                    f.name(),
                    q[FUNCTION][i],
                    if available { "" } else { "  n/a" }
                );
            }
            out += "H: heat map on the battlefield";
        }
        None => out += "Q values: watch a trained model\n(--model RUN_DIR) to see them",
    }
    out
}
