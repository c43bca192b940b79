//! The greedy component action in one state, the same rule for acting and for the
//! target's next action a'.
//!
//! Two networks' Q values take part: the *chooser*'s pick each component's best index
//! and the *evaluator*'s value them (double DQN: online chooses, target evaluates; when
//! acting without a target, one network is both).

use rand::{Rng, RngExt};

use super::action::{
    COMPONENTS, ComponentAction, FUNCTION, SCREEN, SCREEN2, screen_head, used_components,
};
use super::config::{ScreenHeads, Selection};
use crate::env::FunctionId;

/// One state's Q values, one vector per component (`[functions]`, `[heads * S*S]`,
/// `[S*S]`).
pub type QRow = [Vec<f32>; COMPONENTS];

/// How the greedy action is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GreedyRule {
    pub selection: Selection,
    pub heads: ScreenHeads,
    /// S * S.
    pub pixels: usize,
}

/// The greedy action and what the evaluator thinks of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Greedy {
    pub action: ComponentAction,
    /// The evaluator's value of each component at the chosen indices.
    pub values: [f32; COMPONENTS],
    /// Each function's score under the rule (unavailable ones included), by
    /// `FunctionId::ALL` index.
    pub scores: [f32; FunctionId::ALL.len()],
}

/// For `ties` arguments: exact ties go to the first index.
pub fn first_of_ties() -> Option<&'static mut rand_pcg::Pcg64Mcg> {
    None
}

/// Index of the largest value; exact ties go to the first index, or to a uniformly
/// random one of them when `ties` is given.
pub fn best_index(
    values: &[f32],
    allowed: impl Fn(usize) -> bool,
    ties: Option<&mut impl Rng>,
) -> usize {
    let mut best: Option<usize> = None;
    let mut tied = 0u32;
    let mut ties = ties;
    for (i, &v) in values.iter().enumerate() {
        if !allowed(i) {
            continue;
        }
        match best {
            Some(b) if v < values[b] => {}
            Some(b) if v == values[b] => {
                tied += 1;
                if let Some(rng) = ties.as_deref_mut()
                    && rng.random_range(0..tied) == 0
                {
                    best = Some(i);
                }
            }
            _ => {
                best = Some(i);
                tied = 1;
            }
        }
    }
    best.expect("at least one allowed index")
}

impl GreedyRule {
    /// The best pixel of function `function`'s screen head and of screen2, by the chooser.
    pub fn best_pixels(
        &self,
        chooser: &QRow,
        function: u8,
        mut ties: Option<&mut impl Rng>,
    ) -> (u32, u32) {
        let head = screen_head(function, self.heads) * self.pixels;
        let screen = &chooser[SCREEN][head..head + self.pixels];
        (
            best_index(screen, |_| true, ties.as_deref_mut()) as u32,
            best_index(&chooser[SCREEN2], |_| true, ties) as u32,
        )
    }

    /// The greedy action among the functions available (bit i of `available` for
    /// `FunctionId::ALL[i]`).
    pub fn choose(
        &self,
        chooser: &QRow,
        evaluator: &QRow,
        available: u8,
        mut ties: Option<&mut impl Rng>,
    ) -> Greedy {
        let functions = FunctionId::ALL.len();
        let candidates: Vec<(ComponentAction, [f32; COMPONENTS])> = (0..functions as u8)
            .map(|function| {
                let (screen, screen2) = self.best_pixels(chooser, function, ties.as_deref_mut());
                let action = ComponentAction {
                    function,
                    screen,
                    screen2,
                };
                let values = [FUNCTION, SCREEN, SCREEN2]
                    .map(|d| evaluator[d][action.output_index(d, self.heads, self.pixels)]);
                (action, values)
            })
            .collect();
        let scores: [f32; FunctionId::ALL.len()] = std::array::from_fn(|f| match self.selection {
            Selection::FunctionHead => chooser[FUNCTION][f],
            Selection::Joint => {
                let used = used_components(f as u8);
                let (sum, count) = (0..COMPONENTS)
                    .filter(|&d| used[d])
                    .fold((0.0, 0.0), |(s, n), d| (s + candidates[f].1[d], n + 1.0));
                sum / count
            }
        });
        let function = best_index(&scores, |f| available & (1 << f) != 0, ties);
        let (action, values) = candidates[function];
        Greedy {
            action,
            values,
            scores,
        }
    }
}
