//! Start positions, in one of two layouts:
//! - boxes, as the reference maps' `gf_CreateUnits` does it: a coin gives the player one of
//!   the two spawn boxes, each unit is drawn uniformly over its army's box, the enemy's
//!   unit i is the point reflection of the player's unit i (mirrored armies), and a unit
//!   created on top of another is moved to the nearest free spot, as SC2 places units
//!   created without `c_unitCreateIgnorePlacement`;
//! - points, as SMAC's maps do it: each army (or each of its groups) created at its own
//!   fixed point, units moved off each other as SC2 places them;
//! - a cluster: one compact random cluster for the player's army on a random side, and the
//!   enemy's as its point reflection through the map centre (the older scenarios).

use bevy::math::Vec2;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::scenario::{Army, Count, Scenario, SpawnBox, SpawnConfig};

/// Where each army starts this episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub player_on_left: bool,
    /// The centre of the player's spawn box (of its cluster, in the cluster layout): where
    /// the reference maps send the enemy.
    pub player_spawn_centre: Vec2,
    pub player: Vec<Vec2>,
    pub enemy: Vec<Vec2>,
}

pub fn draw_count(count: Count, rng: &mut Pcg64Mcg) -> u32 {
    match count {
        Count::Fixed(n) => n,
        Count::Range { min, max } => rng.random_range(min..=max),
    }
}

/// Draws both armies' positions for one episode, each unit in its army's
/// [`roster`](crate::scenario::Army::roster) order.
pub fn layout(scenario: &Scenario, rng: &mut Pcg64Mcg) -> Layout {
    let player_count = draw_count(scenario.player.count, rng);
    let enemy_count = if scenario.mirrored() {
        player_count
    } else {
        draw_count(scenario.enemy.count, rng)
    };
    let radii = |army: &Army, first: u32| -> Vec<f32> {
        army.roster(first).iter().map(|u| u.radius).collect()
    };
    let player = radii(&scenario.player, player_count);
    let enemy = radii(&scenario.enemy, enemy_count);
    match (&scenario.spawn.points, scenario.spawn_boxes()) {
        (Some(points), _) => at_points(
            scenario,
            points,
            [player_count, enemy_count],
            &player,
            &enemy,
        ),
        (None, Some(boxes)) => scatter(scenario, boxes, &player, &enemy, rng),
        // A cluster has one spacing: the largest unit's.
        (None, None) => clustered(scenario, &player, &enemy, rng),
    }
}

fn largest(radii: &[f32]) -> f32 {
    radii.iter().copied().fold(0.0, f32::max)
}

/// The points layout (see the module's notes): nothing is drawn.
fn at_points(
    scenario: &Scenario,
    [player_points, enemy_points]: &[Vec<[f32; 2]>; 2],
    [player_first, enemy_first]: [u32; 2],
    player_radii: &[f32],
    enemy_radii: &[f32],
) -> Layout {
    let map = Vec2::new(scenario.map_width, scenario.map_height);
    let mut placed: Vec<(Vec2, f32)> = Vec::with_capacity(player_radii.len() + enemy_radii.len());
    let mut army = |army: &Army, first: u32, points: &[[f32; 2]], radii: &[f32]| -> Vec<Vec2> {
        // One point for the army, or one per group.
        let group_point = |group: usize| Vec2::from(points[group.min(points.len() - 1)]);
        (army.groups(first).enumerate())
            .flat_map(|(group, (_, n))| std::iter::repeat_n(group_point(group), n as usize))
            .zip(radii)
            .map(|(point, &radius)| {
                let p = place(&placed, point, radius, map);
                placed.push((p, radius));
                p
            })
            .collect()
    };
    let player = army(&scenario.player, player_first, player_points, player_radii);
    let enemy = army(&scenario.enemy, enemy_first, enemy_points, enemy_radii);
    let centre = |points: &[[f32; 2]]| {
        points.iter().copied().map(Vec2::from).sum::<Vec2>() / points.len() as f32
    };
    let (player_centre, enemy_centre) = (centre(player_points), centre(enemy_points));
    Layout {
        player_on_left: player_centre.x <= enemy_centre.x,
        player_spawn_centre: player_centre,
        player,
        enemy,
    }
}

/// The boxes layout (see the module's notes).
fn scatter(
    scenario: &Scenario,
    [first, second]: [SpawnBox; 2],
    player_radii: &[f32],
    enemy_radii: &[f32],
    rng: &mut Pcg64Mcg,
) -> Layout {
    let (own, other) = if rng.random_bool(0.5) {
        (first, second)
    } else {
        (second, first)
    };
    let map = Vec2::new(scenario.map_width, scenario.map_height);
    let mut placed: Vec<(Vec2, f32)> = Vec::with_capacity(player_radii.len() + enemy_radii.len());
    let mut player = Vec::with_capacity(player_radii.len());
    for &radius in player_radii {
        let wanted = own.centre() + uniform_offset(own.half_size(), rng);
        let p = place(&placed, wanted, radius, map);
        placed.push((p, radius));
        player.push(p);
    }
    let enemy: Vec<Vec2> = if scenario.mirrored() {
        // The reflection of where each player unit stands: the placement problem of the
        // enemy's box is the player's reflected, so its answer is too.
        let through = own.centre() + other.centre();
        player.iter().map(|p| through - *p).collect()
    } else {
        (enemy_radii.iter())
            .map(|_| other.centre() + uniform_offset(other.half_size(), rng))
            .collect()
    };
    let enemy = (enemy.into_iter().zip(enemy_radii))
        .map(|(wanted, &radius)| {
            let p = place(&placed, wanted, radius, map);
            placed.push((p, radius));
            p
        })
        .collect();
    Layout {
        player_on_left: own.centre().x < other.centre().x,
        player_spawn_centre: own.centre(),
        player,
        enemy,
    }
}

/// Uniform over a box of these half extents, one draw per axis (the maps' `RandomFixed`).
fn uniform_offset(half: Vec2, rng: &mut Pcg64Mcg) -> Vec2 {
    Vec2::new(uniform(rng, -half.x, half.x), uniform(rng, -half.y, half.y))
}

/// Where SC2 puts a unit created at `wanted` among `placed` units (centre, radius): there,
/// if that spot is free and on the map; otherwise the nearest free spot, searched on rings
/// a quarter radius apart, each ring from the side facing away from the nearest unit in
/// the way. Touching is free; overlapping is not.
pub fn place(placed: &[(Vec2, f32)], wanted: Vec2, radius: f32, map: Vec2) -> Vec2 {
    let lo = Vec2::splat(radius);
    let hi = (map - radius).max(lo);
    let wanted = wanted.clamp(lo, hi);
    let free = |c: Vec2| {
        placed
            .iter()
            .all(|(q, r)| c.distance_squared(*q) >= (radius + r) * (radius + r))
    };
    if free(wanted) {
        return wanted;
    }
    let in_the_way = placed
        .iter()
        .min_by(|(a, ra), (b, rb)| (a.distance(wanted) - ra).total_cmp(&(b.distance(wanted) - rb)))
        .map(|(q, _)| *q)
        .expect("a spot is taken, so something is placed");
    let away = (wanted - in_the_way).to_angle();
    let step = radius / 4.0;
    let reach = map.length();
    let mut ring = 1;
    while ring as f32 * step <= reach {
        let distance = ring as f32 * step;
        let spots = ((std::f32::consts::TAU * distance / step).ceil() as i32).max(8);
        let turn = std::f32::consts::TAU / spots as f32;
        // Nearest the way out first: 0, +1, -1, +2, -2, ... steps around the ring.
        for k in 0..spots {
            let step_round = if k % 2 == 0 { k / 2 } else { -(k + 1) / 2 };
            let c = wanted + Vec2::from_angle(away + step_round as f32 * turn) * distance;
            if c.cmpge(lo).all() && c.cmple(hi).all() && free(c) {
                return c;
            }
        }
        ring += 1;
    }
    // Validation leaves room on the map for every unit; a spot the rings missed is not
    // worth failing an episode over: physics pushes the pair apart.
    wanted
}

/// The cluster layout (see the module's notes).
fn clustered(
    scenario: &Scenario,
    player_radii: &[f32],
    enemy_radii: &[f32],
    rng: &mut Pcg64Mcg,
) -> Layout {
    let (player_radius, enemy_radius) = (largest(player_radii), largest(enemy_radii));
    let player_on_left = rng.random_bool(0.5);
    let spawn = &scenario.spawn;
    let (w, h) = (scenario.map_width, scenario.map_height);
    let reflect = |p: Vec2| Vec2::new(w, h) - p;

    let room = half_room(scenario);
    let player_shape = cluster_within(
        player_radii.len() as u32,
        player_radius,
        spawn.gap,
        room,
        rng,
    );
    let extent = shape_extent(&player_shape, player_radius);
    // Centre of the player's cluster as if it were on the left; mirrored below if not.
    let x_lo = spawn.edge_margin + extent.x;
    let x_hi = w / 2.0 - spawn.separation / 2.0 - extent.x;
    let y_lo = spawn.edge_margin + extent.y;
    let y_hi = h - spawn.edge_margin - extent.y;
    let mut centre = Vec2::new(uniform(rng, x_lo, x_hi), uniform(rng, y_lo, y_hi));
    if !player_on_left {
        centre = reflect(centre);
    }
    let player: Vec<Vec2> = player_shape
        .iter()
        .map(|o| centre + if player_on_left { *o } else { -*o })
        .collect();
    let enemy = if scenario.mirrored() {
        player.iter().map(|p| reflect(*p)).collect()
    } else {
        let shape = cluster_within(enemy_radii.len() as u32, enemy_radius, spawn.gap, room, rng);
        let enemy_centre = reflect(centre);
        shape.iter().map(|o| enemy_centre + *o).collect()
    };
    Layout {
        player_on_left,
        player_spawn_centre: centre,
        player,
        enemy,
    }
}

/// Half-width and half-height a cluster may take: its side of the map, less the edge
/// margin and half the separation between the armies.
pub fn half_room(scenario: &Scenario) -> Vec2 {
    half_room_of(scenario.map_width, scenario.map_height, &scenario.spawn)
}

pub fn half_room_of(map_width: f32, map_height: f32, spawn: &SpawnConfig) -> Vec2 {
    Vec2::new(
        (map_width / 2.0 - spawn.separation / 2.0 - spawn.edge_margin) / 2.0,
        (map_height - 2.0 * spawn.edge_margin) / 2.0,
    )
}

/// A random cluster that fits in `room` (half extents); after a few misses, the densest
/// arrangement. Validation guarantees that the densest one fits.
pub fn cluster_within(
    count: u32,
    radius: f32,
    gap: f32,
    room: Vec2,
    rng: &mut Pcg64Mcg,
) -> Vec<Vec2> {
    const TRIES: usize = 20;
    for _ in 0..TRIES {
        let shape = cluster(count, radius, gap, rng);
        if shape_extent(&shape, radius).cmple(room).all() {
            return shape;
        }
    }
    densest_cluster(count, radius, gap)
}

/// `count` points of a hexagonal lattice nearest its centre: the most compact arrangement.
pub fn densest_cluster(count: u32, radius: f32, gap: f32) -> Vec<Vec2> {
    let spacing = 2.0 * radius + gap;
    let rings = (count as f32).sqrt().ceil() as i32 + 1;
    let mut lattice: Vec<Vec2> = (-rings..=rings)
        .flat_map(|row| {
            (-rings..=rings).map(move |col| {
                Vec2::new(
                    (col as f32 + 0.5 * (row.rem_euclid(2)) as f32) * spacing,
                    row as f32 * spacing * 0.866_025_4,
                )
            })
        })
        .collect();
    lattice.sort_by(|a, b| {
        a.length_squared()
            .total_cmp(&b.length_squared())
            .then(a.to_angle().total_cmp(&b.to_angle()))
    });
    lattice.truncate(count as usize);
    recentre(&mut lattice);
    lattice
}

fn recentre(points: &mut [Vec2]) {
    let (min, max) = points.iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), p| {
        (lo.min(*p), hi.max(*p))
    });
    let mid = (min + max) / 2.0;
    points.iter_mut().for_each(|p| *p -= mid);
}

/// Uniform in [lo, hi]; the midpoint, drawing nothing, when the interval is empty.
pub(super) fn uniform(rng: &mut Pcg64Mcg, lo: f32, hi: f32) -> f32 {
    if hi > lo {
        rng.random_range(lo..=hi)
    } else {
        (lo + hi) / 2.0
    }
}

/// A compact blob of `count` non-overlapping circles, centred on the origin. Grows by
/// placing each new unit against a random existing one, keeping the candidate nearest
/// the centre, which gives round, dense, random shapes.
pub fn cluster(count: u32, radius: f32, gap: f32, rng: &mut Pcg64Mcg) -> Vec<Vec2> {
    const CANDIDATES: usize = 16;
    let spacing = 2.0 * radius + gap;
    let mut points = Vec::with_capacity(count as usize);
    if count == 0 {
        return points;
    }
    points.push(Vec2::ZERO);
    let mut sum = Vec2::ZERO;
    while points.len() < count as usize {
        let centroid = sum / points.len() as f32;
        let mut best: Option<(f32, Vec2)> = None;
        for _ in 0..CANDIDATES {
            let anchor = points[rng.random_range(0..points.len())];
            let angle = rng.random_range(0.0..std::f32::consts::TAU);
            let candidate = anchor + Vec2::from_angle(angle) * spacing * 1.0001;
            let free = points
                .iter()
                .all(|p| p.distance_squared(candidate) >= spacing * spacing);
            let d = candidate.distance_squared(centroid);
            if free && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, candidate));
            }
        }
        if let Some((_, p)) = best {
            sum += p;
            points.push(p);
        }
    }
    // Centre the bounding box on the origin so the extent is symmetric.
    recentre(&mut points);
    points
}

/// Half-width and half-height of the cluster including the units' bodies.
pub fn shape_extent(points: &[Vec2], radius: f32) -> Vec2 {
    points.iter().fold(Vec2::ZERO, |e, p| e.max(p.abs())) + Vec2::splat(radius)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn assert_no_overlap(pts: &[Vec2], r: f32) {
        for (i, a) in pts.iter().enumerate() {
            for b in &pts[i + 1..] {
                assert!(
                    a.distance(*b) >= 2.0 * r + 0.15 - 1e-4,
                    "{a} and {b} overlap"
                );
            }
        }
    }

    #[test]
    fn clusters_do_not_overlap_and_fit_their_room() {
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        for &(n, r) in &[(1, 0.375), (8, 0.375), (32, 0.375), (32, 0.625)] {
            let dense = densest_cluster(n, r, 0.15);
            assert_eq!(dense.len(), n as usize);
            assert_no_overlap(&dense, r);
            let room = shape_extent(&dense, r) * 1.2;
            for _ in 0..50 {
                let pts = cluster_within(n, r, 0.15, room, &mut rng);
                assert_eq!(pts.len(), n as usize);
                assert_no_overlap(&pts, r);
                assert!(shape_extent(&pts, r).cmple(room).all());
            }
        }
    }
}
