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

/// How exact ties between greedy values are broken.
pub enum Ties<'a> {
    /// The first index wins.
    First,
    /// A uniformly random one of the tied indices wins.
    Random(&'a mut dyn Rng),
}

impl Ties<'_> {
    /// Whether tie number `tied` (counted from 1, the standing best) takes the place.
    fn take(&mut self, tied: u32) -> bool {
        match self {
            Ties::First => false,
            Ties::Random(rng) => rng.random_range(0..tied) == 0,
        }
    }

    /// The same rule again, for another pick in the same state.
    fn reborrow(&mut self) -> Ties<'_> {
        match self {
            Ties::First => Ties::First,
            Ties::Random(rng) => Ties::Random(&mut **rng),
        }
    }
}

/// Index of the largest value among the allowed; exact ties are broken by `ties`.
fn best_index(values: &[f32], allowed: impl Fn(usize) -> bool, mut ties: Ties) -> usize {
    let mut best: Option<usize> = None;
    let mut tied = 0u32;
    for (i, &v) in values.iter().enumerate() {
        if !allowed(i) {
            continue;
        }
        match best {
            Some(b) if v < values[b] => {}
            Some(b) if v == values[b] => {
                tied += 1;
                if ties.take(tied) {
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
    /// The rule for a network whose screen is `screen_size` pixels square.
    pub fn new(selection: Selection, heads: ScreenHeads, screen_size: usize) -> Self {
        Self {
            selection,
            heads,
            pixels: screen_size * screen_size,
        }
    }

    /// The best pixel of function `function`'s screen head and of screen2, by the chooser.
    pub fn best_pixels(&self, chooser: &QRow, function: u8, mut ties: Ties) -> (u32, u32) {
        let head = screen_head(function, self.heads) * self.pixels;
        let screen = &chooser[SCREEN][head..head + self.pixels];
        (
            best_index(screen, |_| true, ties.reborrow()) as u32,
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
        mut ties: Ties,
    ) -> Greedy {
        let functions = FunctionId::ALL.len();
        let candidates: Vec<(ComponentAction, [f32; COMPONENTS])> = (0..functions as u8)
            .map(|function| {
                let (screen, screen2) = self.best_pixels(chooser, function, ties.reborrow());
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

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    use super::*;
    use crate::agent::test_support::close;

    fn q_row(function: [f32; 5], screen: Vec<f32>, screen2: Vec<f32>) -> QRow {
        [function.to_vec(), screen, screen2]
    }

    #[test]
    fn joint_selection_scores_each_function_by_its_components_valued_by_the_evaluator() {
        let pixels = 4;
        let rule = |selection, heads| GreedyRule::new(selection, heads, 2);
        // Chooser: no_op 1.0 tops the function head; attack's best pixel is 2 (value 3.0).
        let chooser = q_row(
            [1.0, 0.0, 0.5, 0.4, 0.0],
            vec![0.0, 0.0, 3.0, 0.0],
            vec![0.0; 4],
        );
        let reference = rule(Selection::FunctionHead, ScreenHeads::Shared);
        let greedy = reference.choose(&chooser, &chooser, 0b11111, Ties::First);
        assert_eq!(greedy.action.function, 0, "the function head alone: no_op");
        // Joint, one network: attack = (0.4 + 3.0) / 2 = 1.7 beats no_op 1.0 and
        // select_rect (0 + 3 + 0) / 3 = 1.
        let joint = rule(Selection::Joint, ScreenHeads::Shared);
        let greedy = joint.choose(&chooser, &chooser, 0b11111, Ties::First);
        assert_eq!((greedy.action.function, greedy.action.screen), (3, 2));
        assert!(close(greedy.scores[3], 1.7, 1e-6) && close(greedy.scores[1], 1.0, 1e-6));
        assert_eq!(greedy.values, [0.4, 3.0, 0.0]);
        // The evaluator values the chooser's pixel: an overestimated pixel does not win.
        let evaluator = q_row(
            [1.0, 0.0, 0.5, 0.4, 0.0],
            vec![0.0, 0.0, 0.2, 0.0],
            vec![0.0; 4],
        );
        let greedy = joint.choose(&chooser, &evaluator, 0b11111, Ties::First);
        assert_eq!(greedy.action.function, 0, "(0.4 + 0.2) / 2 < 1");
        // Unavailable functions are never chosen, whatever their score.
        let greedy = joint.choose(&chooser, &chooser, 0b00100, Ties::First);
        assert_eq!(greedy.action.function, 2);
        // Per-function heads: attack reads head 1, move head 2, select_rect head 0.
        let per_function = rule(Selection::Joint, ScreenHeads::PerFunction);
        let mut screen = vec![0.0; 3 * pixels];
        screen[pixels + 1] = 2.0; // attack's best: pixel 1
        screen[2 * pixels + 3] = 5.0; // move's best: pixel 3
        let q = q_row([0.0; 5], screen, vec![0.0; 4]);
        let greedy = per_function.choose(&q, &q, 0b11111, Ties::First);
        assert_eq!((greedy.action.function, greedy.action.screen), (4, 3));
        let greedy = per_function.choose(&q, &q, 0b01001, Ties::First);
        assert_eq!((greedy.action.function, greedy.action.screen), (3, 1));
    }

    #[test]
    fn exact_ties_go_to_the_first_index_or_spread_evenly_at_random() {
        let values = [1.0, 3.0, 0.0, 3.0, 3.0];
        assert_eq!(best_index(&values, |_| true, Ties::First), 1);
        assert_eq!(best_index(&values, |i| i != 1, Ties::First), 3);
        let mut rng = Pcg64Mcg::seed_from_u64(4);
        let mut counts = [0u32; 5];
        for _ in 0..3000 {
            counts[best_index(&values, |_| true, Ties::Random(&mut rng))] += 1;
        }
        assert_eq!(counts[0] + counts[2], 0);
        for i in [1, 3, 4] {
            assert!((900..1100).contains(&counts[i]), "{counts:?}");
        }
    }
}
