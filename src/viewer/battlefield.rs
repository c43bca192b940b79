//! The battlefield: the agent's camera square with the map in it, units as discs coloured
//! by side and sized by radius, health and shield bars, selection rings, weapon fire
//! from attacker to victim, order targets, and (for models) the Q heat map underneath.
//!
//! The sprites are entities kept from frame to frame (one set per unit slot, more slots
//! spawned when more units show up), set each frame from what is shown and hidden when
//! they have nothing to show; lines and rings are gizmos, drawn afresh every frame.

use bevy::asset::RenderAssetUsages;
use bevy::math::Isometry2d;
use bevy::prelude::*;
use bevy::sprite::Anchor;

use super::controls::HeatMap;
use super::driver::{Game, Shown, ViewerSet};
use super::layout::{FIELD_SIDE, FieldLayout};
use super::palette;
use super::panel::{PanelImages, square_image};
use crate::env::FunctionId;
use crate::sim::{Order, Side, UnitState};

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

/// A sprite of the battlefield. Sprites of equal depth are drawn in spawn order, so each
/// unit slot's pieces are spawned together, slot after slot, as the units are listed.
#[derive(Component, Debug, Clone, Copy)]
enum Piece {
    /// The agent's camera square.
    Camera,
    /// The part of the map inside the camera square.
    Map,
    /// The Q heat map of the choice being played out, under the units.
    Heat,
    /// Unit `slot`'s disc.
    Disc(usize),
    /// Unit `slot`'s bar `bar` (0: health, 1: shields, when it has them): its dark back
    /// and its filled part.
    BarBack(usize, usize),
    BarFill(usize, usize),
}

impl Piece {
    fn of_unit(slot: usize) -> [Piece; 5] {
        [
            Piece::Disc(slot),
            Piece::BarBack(slot, 0),
            Piece::BarFill(slot, 0),
            Piece::BarBack(slot, 1),
            Piece::BarFill(slot, 1),
        ]
    }
}

/// How a piece looks this frame.
struct Look {
    image: Handle<Image>,
    color: Color,
    size: Vec2,
    anchor: Anchor,
    at: Vec3,
}

impl Look {
    fn rect(min: Vec2, size: Vec2, z: f32, color: Color) -> Self {
        Self {
            image: Handle::default(),
            color,
            size,
            anchor: Anchor::BOTTOM_LEFT,
            at: min.extend(z),
        }
    }

    fn sprite(&self) -> Sprite {
        Sprite {
            image: self.image.clone(),
            color: self.color,
            custom_size: Some(self.size),
            ..default()
        }
    }
}

/// What the pieces are drawn from this frame.
struct Scene<'a> {
    layout: FieldLayout,
    /// The map's size in world units.
    map: Vec2,
    units: &'a [UnitState],
    texture: &'a Handle<Image>,
    /// The heat map's image, when it is on.
    heat: Option<Handle<Image>>,
}

impl Scene<'_> {
    fn look(&self, piece: Piece) -> Option<Look> {
        let layout = self.layout;
        match piece {
            Piece::Camera => Some(Look::rect(
                self.camera_min(),
                Vec2::splat(FIELD_SIDE),
                0.0,
                palette::OFF_MAP,
            )),
            Piece::Map => {
                let map_min = layout.to_window(Vec2::ZERO);
                let map_max = layout.to_window(self.map);
                let camera_min = self.camera_min();
                let camera_max = camera_min + Vec2::splat(FIELD_SIDE);
                let (lo, hi) = (map_min.max(camera_min), map_max.min(camera_max));
                (hi.x > lo.x && hi.y > lo.y).then(|| Look::rect(lo, hi - lo, 1.0, palette::MAP))
            }
            Piece::Heat => Some(Look {
                image: self.heat.clone()?,
                color: Color::srgba(1.0, 1.0, 1.0, 0.6),
                size: Vec2::splat(FIELD_SIDE),
                anchor: Anchor::CENTER,
                at: layout.centre().extend(2.0),
            }),
            Piece::Disc(slot) => {
                let u = self.units.get(slot)?;
                Some(Look {
                    image: self.texture.clone(),
                    color: palette::side_colour(u.side),
                    size: Vec2::splat(2.0 * (u.radius * layout.scale())),
                    anchor: Anchor::CENTER,
                    at: layout.to_window(u.position).extend(3.0),
                })
            }
            Piece::BarBack(slot, bar) => {
                let (at, width, _, _) = self.bar(slot, bar)?;
                Some(Look::rect(
                    at - Vec2::ONE,
                    Vec2::new(width + 2.0, BAR_HEIGHT + 2.0),
                    4.0,
                    palette::BAR_BACK,
                ))
            }
            Piece::BarFill(slot, bar) => {
                let (at, width, frac, colour) = self.bar(slot, bar)?;
                (frac > 0.0)
                    .then(|| Look::rect(at, Vec2::new(width * frac, BAR_HEIGHT), 5.0, colour))
            }
        }
    }

    /// The window position of the camera square's bottom-left corner.
    fn camera_min(&self) -> Vec2 {
        let camera = self.layout.camera;
        self.layout
            .to_window(camera.centre - Vec2::splat(camera.width / 2.0))
    }

    /// Bar `bar` of unit `slot`: its left end, full width, filled fraction and colour.
    fn bar(&self, slot: usize, bar: usize) -> Option<(Vec2, f32, f32, Color)> {
        let u = self.units.get(slot)?;
        let (current, max, colour) = match bar {
            0 => (u.health.current, u.health.max, palette::HEALTH),
            _ if u.shields.max > 0.0 => (u.shields.current, u.shields.max, palette::SHIELDS),
            _ => return None,
        };
        let centre = self.layout.to_window(u.position);
        let (left, width) = health_bar(centre, u.radius * self.layout.scale());
        let at = left + Vec2::new(0.0, bar as f32 * (BAR_HEIGHT + 2.0));
        Some((at, width, (current / max).clamp(0.0, 1.0), colour))
    }
}

pub struct BattlefieldPlugin;

impl Plugin for BattlefieldPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Startup, setup).add_systems(
            Update,
            (update_sprites, draw_gizmos).in_set(ViewerSet::Draw),
        );
    }
}

/// The unit texture and the pieces that are there whatever the units.
fn setup(mut commands: Commands, mut images: ResMut<Assets<Image>>) {
    commands.insert_resource(UnitTexture(images.add(unit_texture())));
    for piece in [Piece::Camera, Piece::Map, Piece::Heat] {
        commands.spawn((piece, Sprite::default(), Visibility::Hidden));
    }
}

/// A white disc (soft edge, a slightly darker rim so that touching units stay apart),
/// tinted per side.
fn unit_texture() -> Image {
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
    square_image(N, data, RenderAssetUsages::RENDER_WORLD)
}

#[allow(clippy::too_many_arguments)]
fn update_sprites(
    mut commands: Commands,
    mut pieces: Query<(
        &Piece,
        &mut Sprite,
        &mut Anchor,
        &mut Transform,
        &mut Visibility,
    )>,
    mut slots: Local<usize>,
    shown: Res<Shown>,
    game: Res<Game>,
    texture: Res<UnitTexture>,
    panel: Option<Res<PanelImages>>,
    heat: Res<HeatMap>,
) {
    let map = game.scenario();
    let heat_image = shown
        .view()
        .filter(|view| view.choice.q.is_some())
        .and(panel.as_ref())
        .and_then(|panel| heat.component().map(|c| panel.q[c].clone()));
    let scene = Scene {
        layout: shown.layout(),
        map: Vec2::new(map.map_width, map.map_height),
        units: &shown.frame().units,
        texture: &texture.0,
        heat: heat_image,
    };
    for (piece, mut sprite, mut anchor, mut transform, mut visibility) in &mut pieces {
        let Some(look) = scene.look(*piece) else {
            visibility.set_if_neq(Visibility::Hidden);
            continue;
        };
        *sprite = look.sprite();
        anchor.set_if_neq(look.anchor);
        transform.translation = look.at;
        visibility.set_if_neq(Visibility::Inherited);
    }
    // Units beyond the slots there are: new slots, drawn from this frame on.
    for slot in *slots..scene.units.len() {
        for piece in Piece::of_unit(slot) {
            let bundle = match scene.look(piece) {
                Some(look) => (
                    piece,
                    look.sprite(),
                    look.anchor,
                    Transform::from_translation(look.at),
                    Visibility::Inherited,
                ),
                None => (
                    piece,
                    Sprite::default(),
                    Anchor::default(),
                    Transform::default(),
                    Visibility::Hidden,
                ),
            };
            commands.spawn(bundle);
        }
    }
    *slots = (*slots).max(scene.units.len());
}

fn cross(gizmos: &mut Gizmos, at: Vec2, size: f32, color: Color) {
    gizmos.line_2d(at - Vec2::splat(size), at + Vec2::splat(size), color);
    gizmos.line_2d(
        at + Vec2::new(-size, size),
        at + Vec2::new(size, -size),
        color,
    );
}

/// Lines and rings: the heat map's best pixel, selection rings, order targets, weapon
/// fire, and the points the choice clicked.
fn draw_gizmos(
    shown: Res<Shown>,
    panel: Option<Res<PanelImages>>,
    heat: Res<HeatMap>,
    mut gizmos: Gizmos,
) {
    let layout = shown.layout();
    let k = layout.scale();
    let view = shown.view();

    if let (Some(view), Some(_)) = (view, &panel)
        && let Some(q) = &view.choice.q
        && let Some(c) = heat.component()
    {
        let size = view.observation.size;
        let best = crate::agent::action::argmax(&q[1 + c]);
        cross(
            &mut gizmos,
            layout.screen_pixel(best % size, best / size),
            6.0,
            palette::CHOSEN,
        );
    }

    for u in &shown.frame().units {
        let centre = layout.to_window(u.position);
        if u.selected {
            gizmos
                .circle_2d(
                    Isometry2d::from_translation(centre),
                    u.radius * k + 3.0,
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

    for f in shown.flashes() {
        let (from, to) = (layout.to_window(f.from), layout.to_window(f.to));
        let dir = (to - from).normalize_or_zero();
        gizmos.line_2d(
            from + dir * f.from_radius * k,
            to - dir * f.to_radius * k * 0.5,
            palette::fire_colour(f.side).with_alpha(f.fade()),
        );
    }

    if let Some(view) = view {
        let a = view.choice.action;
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
