//! The battlefield: the agent's camera square with the map in it, units as discs coloured
//! by side and sized by radius, health and shield bars, selection rings, weapon fire
//! from attacker to victim, order targets, and (for models) the Q heat map underneath.

use bevy::asset::RenderAssetUsages;
use bevy::math::Isometry2d;
use bevy::prelude::*;
use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat};
use bevy::sprite::Anchor;

use super::controls::HeatMap;
use super::driver::{Driver, FLASH_LOOPS, ViewerSet};
use super::layout::{FIELD_SIDE, FieldLayout};
use super::panel::PanelImages;
use crate::env::FunctionId;
use crate::sim::{Order, Side};

pub mod palette {
    use bevy::color::Color;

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
}

/// Health and shield bars: at least this wide (pixels), this tall, this far apart.
pub const BAR_MIN_WIDTH: f32 = 18.0;
pub const BAR_HEIGHT: f32 = 4.0;
pub const BAR_GAP: f32 = 6.0;

/// Where a unit's health bar is drawn (window coordinates of its left end, and its full
/// width), given the unit's centre and radius in the window.
pub fn health_bar(centre: Vec2, radius_px: f32) -> (Vec2, f32) {
    let width = (2.0 * radius_px).max(BAR_MIN_WIDTH);
    (
        Vec2::new(centre.x - width / 2.0, centre.y + radius_px + BAR_GAP),
        width,
    )
}

#[derive(Resource)]
pub struct UnitTexture(pub Handle<Image>);

/// Entities drawn for one frame only.
#[derive(Component)]
pub struct Transient;

pub struct BattlefieldPlugin;

impl Plugin for BattlefieldPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Startup, make_texture)
            .add_systems(Update, draw.in_set(ViewerSet::Draw));
    }
}

/// A white disc (soft edge, a slightly darker rim so that touching units stay apart),
/// tinted per side.
fn make_texture(mut commands: Commands, mut images: ResMut<Assets<Image>>) {
    const N: u32 = 64;
    let mut data = Vec::with_capacity((N * N * 4) as usize);
    let c = N as f32 / 2.0;
    for y in 0..N {
        for x in 0..N {
            let d = Vec2::new(x as f32 + 0.5 - c, y as f32 + 0.5 - c).length() / c;
            let alpha = ((1.0 - d) * c).clamp(0.0, 1.0);
            let shade = if d > 0.82 { 0.6 } else { 1.0 };
            let v = (shade * 255.0) as u8;
            data.extend([v, v, v, (alpha * 255.0) as u8]);
        }
    }
    let image = Image::new(
        Extent3d {
            width: N,
            height: N,
            depth_or_array_layers: 1,
        },
        TextureDimension::D2,
        data,
        TextureFormat::Rgba8UnormSrgb,
        RenderAssetUsages::RENDER_WORLD,
    );
    commands.insert_resource(UnitTexture(images.add(image)));
}

pub fn side_colour(side: Side) -> Color {
    match side {
        Side::Player => palette::PLAYER,
        Side::Enemy => palette::ENEMY,
    }
}

fn rect(commands: &mut Commands, min: Vec2, size: Vec2, z: f32, color: Color) {
    commands.spawn((
        Transient,
        Sprite::from_color(color, size),
        Anchor::BOTTOM_LEFT,
        Transform::from_translation(min.extend(z)),
    ));
}

fn cross(gizmos: &mut Gizmos, at: Vec2, size: f32, color: Color) {
    gizmos.line_2d(at - Vec2::splat(size), at + Vec2::splat(size), color);
    gizmos.line_2d(
        at + Vec2::new(-size, size),
        at + Vec2::new(size, -size),
        color,
    );
}

#[allow(clippy::too_many_arguments)]
fn draw(
    mut commands: Commands,
    old: Query<Entity, With<Transient>>,
    driver: Res<Driver>,
    texture: Option<Res<UnitTexture>>,
    panel: Option<Res<PanelImages>>,
    heat: Res<HeatMap>,
    mut gizmos: Gizmos,
) {
    for e in &old {
        commands.entity(e).despawn();
    }
    let Some(texture) = texture else { return };
    let layout: FieldLayout = driver.layout;
    let k = layout.scale();
    let camera = layout.camera;

    // The camera square, then the map inside it.
    let half = Vec2::splat(camera.width / 2.0);
    rect(
        &mut commands,
        layout.to_window(camera.centre - half),
        Vec2::splat(FIELD_SIDE),
        0.0,
        palette::OFF_MAP,
    );
    let map = &driver.played;
    let map_min = layout.to_window(Vec2::ZERO);
    let map_max = layout.to_window(Vec2::new(map.map_width, map.map_height));
    let field_min = layout.to_window(camera.centre - half);
    let field_max = field_min + Vec2::splat(FIELD_SIDE);
    let (lo, hi) = (map_min.max(field_min), map_max.min(field_max));
    if hi.x > lo.x && hi.y > lo.y {
        rect(&mut commands, lo, hi - lo, 1.0, palette::MAP);
    }

    // The Q heat map of the decision being played out, under the units.
    if let (Some(view), Some(panel)) = (&driver.view, &panel)
        && let Some(q) = &view.decision.q
    {
        let component = match *heat {
            HeatMap::Screen => Some(0),
            HeatMap::Screen2 => Some(1),
            HeatMap::Off => None,
        };
        if let Some(c) = component {
            commands.spawn((
                Transient,
                Sprite {
                    image: panel.q[c].clone(),
                    color: Color::srgba(1.0, 1.0, 1.0, 0.6),
                    custom_size: Some(Vec2::splat(FIELD_SIDE)),
                    ..default()
                },
                Transform::from_translation(layout.centre().extend(2.0)),
            ));
            let size = view.observation.size;
            let best = crate::agent::action::argmax(&q[1 + c]);
            cross(
                &mut gizmos,
                layout.screen_pixel(best % size, best / size),
                6.0,
                palette::CHOSEN,
            );
        }
    }

    let units = &driver.shown.units;
    for u in units {
        let centre = layout.to_window(u.position);
        let r = u.radius * k;
        commands.spawn((
            Transient,
            Sprite {
                image: texture.0.clone(),
                color: side_colour(u.side),
                custom_size: Some(Vec2::splat(2.0 * r)),
                ..default()
            },
            Transform::from_translation(centre.extend(3.0)),
        ));
        let (left, width) = health_bar(centre, r);
        let bars = [
            Some((u.health.current, u.health.max, palette::HEALTH)),
            (u.shields.max > 0.0).then_some((u.shields.current, u.shields.max, palette::SHIELDS)),
        ];
        for (i, (current, max, colour)) in bars.into_iter().flatten().enumerate() {
            let at = left + Vec2::new(0.0, i as f32 * (BAR_HEIGHT + 2.0));
            rect(
                &mut commands,
                at - Vec2::ONE,
                Vec2::new(width + 2.0, BAR_HEIGHT + 2.0),
                4.0,
                palette::BAR_BACK,
            );
            let frac = (current / max).clamp(0.0, 1.0);
            if frac > 0.0 {
                rect(
                    &mut commands,
                    at,
                    Vec2::new(width * frac, BAR_HEIGHT),
                    5.0,
                    colour,
                );
            }
        }
        if u.selected {
            gizmos
                .circle_2d(
                    Isometry2d::from_translation(centre),
                    r + 3.0,
                    palette::SELECTED,
                )
                .resolution(32);
        }
        let (target, colour) = match u.order {
            Order::Move(p) => (Some(p), palette::MOVE_TARGET),
            Order::AttackMove(p) => (Some(p), palette::ATTACK_TARGET),
            Order::Idle | Order::AttackUnit(_) => (None, Color::NONE),
        };
        if let Some(p) = target {
            let alpha = if u.side == Side::Player { 0.35 } else { 0.12 };
            gizmos.line_2d(centre, layout.to_window(p), colour.with_alpha(alpha));
            cross(&mut gizmos, layout.to_window(p), 5.0, colour);
        }
    }

    for f in &driver.flashes {
        let (from, to) = (layout.to_window(f.from), layout.to_window(f.to));
        let dir = (to - from).normalize_or_zero();
        let colour = match f.side {
            Side::Player => palette::PLAYER_FIRE,
            Side::Enemy => palette::ENEMY_FIRE,
        };
        let fade = 1.0 - f.age as f32 / FLASH_LOOPS as f32;
        gizmos.line_2d(
            from + dir * f.from_radius * k,
            to - dir * f.to_radius * k * 0.5,
            colour.with_alpha(fade),
        );
    }

    // The points the decision clicked (screen, screen2), when it clicked.
    if let Some(view) = &driver.view {
        let a = view.decision.action;
        if a.function != FunctionId::NoOp {
            for p in a.points.iter().flatten() {
                let at = layout.screen_pixel(p.x as usize, p.y as usize);
                gizmos
                    .circle_2d(Isometry2d::from_translation(at), 4.0, palette::CHOSEN)
                    .resolution(12);
            }
        }
    }
}
