//! How an episode ended, and tallies of endings: one home for the score every table uses.

use serde::{Deserialize, Serialize};

/// The end of an episode, from the player's side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    Win,
    Draw,
    Loss,
}

impl Outcome {
    pub const ALL: [Outcome; 3] = [Outcome::Win, Outcome::Draw, Outcome::Loss];

    /// Win 1, draw 0.5, loss 0: the score SMAC-style tables average.
    pub fn score(self) -> f64 {
        match self {
            Outcome::Win => 1.0,
            Outcome::Draw => 0.5,
            Outcome::Loss => 0.0,
        }
    }

    /// The name files and tables use; serde writes the same (a test keeps them equal).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Win => "win",
            Outcome::Draw => "draw",
            Outcome::Loss => "loss",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Wins, draws and losses over some episodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutcomeCounts {
    pub wins: u32,
    pub draws: u32,
    pub losses: u32,
}

impl OutcomeCounts {
    pub fn record(&mut self, outcome: Outcome) {
        *self.count_mut(outcome) += 1;
    }

    /// Takes back one recorded `outcome` (an episode that is played again).
    pub fn forget(&mut self, outcome: Outcome) {
        let count = self.count_mut(outcome);
        *count = count.saturating_sub(1);
    }

    pub fn episodes(&self) -> u32 {
        self.wins + self.draws + self.losses
    }

    /// The mean of [`Outcome::score`] over the episodes (0 for none).
    pub fn score(&self) -> f64 {
        (self.wins as f64 + self.draws as f64 / 2.0) / self.episodes().max(1) as f64
    }

    fn count_mut(&mut self, outcome: Outcome) -> &mut u32 {
        match outcome {
            Outcome::Win => &mut self.wins,
            Outcome::Draw => &mut self.draws,
            Outcome::Loss => &mut self.losses,
        }
    }
}

impl std::ops::AddAssign for OutcomeCounts {
    fn add_assign(&mut self, other: Self) {
        self.wins += other.wins;
        self.draws += other.draws;
        self.losses += other.losses;
    }
}

impl FromIterator<Outcome> for OutcomeCounts {
    fn from_iter<I: IntoIterator<Item = Outcome>>(outcomes: I) -> Self {
        let mut counts = Self::default();
        outcomes.into_iter().for_each(|o| counts.record(o));
        counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serde_writes_the_names_tables_use() {
        for outcome in Outcome::ALL {
            let json = serde_json::to_string(&outcome).unwrap();
            assert_eq!(json, format!("\"{}\"", outcome.name()));
        }
    }

    #[test]
    fn counts_score_as_the_mean_outcome_score() {
        let counts: OutcomeCounts = [Outcome::Win, Outcome::Draw, Outcome::Loss, Outcome::Win]
            .into_iter()
            .collect();
        assert_eq!((counts.wins, counts.draws, counts.losses), (2, 1, 1));
        assert_eq!(counts.score(), 2.5 / 4.0);
        assert_eq!(OutcomeCounts::default().score(), 0.0);
    }
}
