//! Actions as the network's components see them: a function index and one
//! pixel index per screen argument.

use super::config::ScreenHeads;
use crate::env::{Action, FunctionId, Point};

/// The action components, in network output order.
pub const COMPONENTS: usize = 3;
pub const FUNCTION: usize = 0;
pub const SCREEN: usize = 1;
pub const SCREEN2: usize = 2;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct ComponentAction {
    /// Index into `FunctionId::ALL`.
    pub function: u8,
    /// `y * S + x` for screen and screen2; ignored by functions that do not use them.
    pub screen: u32,
    pub screen2: u32,
}

impl ComponentAction {
    pub fn function_id(&self) -> FunctionId {
        FunctionId::ALL[self.function as usize]
    }

    /// The index component `component` took (the function's own index for FUNCTION).
    pub fn pixel(&self, component: usize) -> u32 {
        match component {
            FUNCTION => self.function as u32,
            SCREEN => self.screen,
            SCREEN2 => self.screen2,
            _ => panic!("component {component} of {COMPONENTS}"),
        }
    }

    /// An environment action on an S x S screen as components (pixels it does not use: 0).
    pub fn from_action(action: &Action, size: usize) -> Self {
        let pixel = |point: Option<Point>| point.map_or(0, |p| p.y * size as u32 + p.x);
        Self {
            function: action.function.index() as u8,
            screen: pixel(action.points[0]),
            screen2: pixel(action.points[1]),
        }
    }

    /// The first point on an S x S screen.
    pub fn screen_point(&self, size: usize) -> Point {
        pixel_point(self.screen, size)
    }

    /// The environment action on an S x S screen.
    pub fn to_action(&self, size: usize) -> Action {
        let (p, p2) = (self.screen_point(size), pixel_point(self.screen2, size));
        match self.function_id() {
            FunctionId::NoOp => Action::no_op(),
            FunctionId::SelectArmy => Action::select_army(),
            FunctionId::SelectRect => Action::select_rect(p, p2),
            FunctionId::AttackScreen => Action::attack_screen(p),
            FunctionId::MoveScreen => Action::move_screen(p),
        }
    }
}

fn pixel_point(pixel: u32, size: usize) -> Point {
    Point::new(pixel % size as u32, pixel / size as u32)
}

/// The functions that point at the screen, in the order of their heads when each has one.
const POINTING: [FunctionId; 3] = [
    FunctionId::SelectRect,
    FunctionId::AttackScreen,
    FunctionId::MoveScreen,
];

/// Screen heads the network has.
pub fn screen_head_count(heads: ScreenHeads) -> usize {
    match heads {
        ScreenHeads::Shared => 1,
        ScreenHeads::PerFunction => POINTING.len(),
    }
}

/// The screen head function `function` reads its first point from. A function that
/// points nowhere reads attack_screen's (what the policy would click if it attacked).
pub fn screen_head(function: u8, heads: ScreenHeads) -> usize {
    match heads {
        ScreenHeads::Shared => 0,
        ScreenHeads::PerFunction => {
            let f = FunctionId::ALL[function as usize];
            POINTING.iter().position(|p| *p == f).unwrap_or_else(|| {
                POINTING
                    .iter()
                    .position(|p| *p == FunctionId::AttackScreen)
                    .expect("attack_screen points")
            })
        }
    }
}

impl ComponentAction {
    /// Where component `component` of this action sits in the network's output row for
    /// that component (`pixels` = S * S): the screen head's offset included.
    pub fn output_index(&self, component: usize, heads: ScreenHeads, pixels: usize) -> usize {
        match component {
            SCREEN => screen_head(self.function, heads) * pixels + self.screen as usize,
            _ => self.pixel(component) as usize,
        }
    }
}

/// Which components a function uses (the function component always).
pub fn used_components(function: u8) -> [bool; COMPONENTS] {
    let points = FunctionId::ALL[function as usize].points();
    [true, points >= 1, points >= 2]
}

/// The available functions as a bit set over `FunctionId::ALL` indices.
pub fn available_bits(available: &[FunctionId]) -> u8 {
    FunctionId::ALL
        .iter()
        .enumerate()
        .filter(|(_, f)| available.contains(f))
        .fold(0, |bits, (i, _)| bits | 1 << i)
}

/// Index of the largest value among `values[i]` with bit i set in `allowed`; ties go to
/// the first index.
pub fn masked_argmax(values: &[f32], allowed: u8) -> usize {
    let mut best: Option<usize> = None;
    for (i, &v) in values.iter().enumerate() {
        if allowed & (1 << i) != 0 && best.is_none_or(|b| v > values[b]) {
            best = Some(i);
        }
    }
    best.expect("at least one available function")
}

/// Index of the largest value; ties go to the first index.
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn environment_actions_round_trip_through_components() {
        let (p, p2) = (Point::new(3, 5), Point::new(7, 0));
        for action in [
            Action::no_op(),
            Action::select_army(),
            Action::select_rect(p, p2),
            Action::attack_screen(p),
            Action::move_screen(p2),
        ] {
            assert_eq!(
                ComponentAction::from_action(&action, 12).to_action(12),
                action
            );
        }
    }

    #[test]
    fn masked_argmax_never_picks_an_unavailable_function() {
        let q = [5.0, 1.0, 9.0, 2.0, 2.0];
        assert_eq!(masked_argmax(&q, 0b11111), 2);
        assert_eq!(masked_argmax(&q, 0b00011), 0);
        assert_eq!(masked_argmax(&q, 0b11010), 3, "ties go to the first index");
        for bits in 1u8..32 {
            let q: Vec<f32> = (0..5)
                .map(|i| ((i * 7 + bits as usize) % 5) as f32)
                .collect();
            assert!(bits & (1 << masked_argmax(&q, bits)) != 0);
        }
    }
}
