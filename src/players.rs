//! Players: observation in, action out. The scripted baselines of the reference work
//! live here; the learned policy implements the same trait.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::env::{Action, FunctionId, Layer, Observation, PLAYER_ENEMY, PLAYER_SELF, Point};

pub trait Player: Send {
    fn name(&self) -> &str;
    /// Must return an action that is valid for `observation`.
    fn act(&mut self, observation: &Observation) -> Action;
}

/// The scripted baselines (docs/environment.md, "Players and the scripted baselines").
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Scripted {
    /// No Action: always no_op (its units still fight what comes in range).
    Na,
    /// Random: a random available function with uniformly random arguments.
    R,
    /// Random Attack: select_army, then attack_screen at a uniformly random pixel.
    Ra,
    /// Attack Weakest Nearest: select_army, then attack the enemy pixel with the fewest
    /// hit points, ties broken by distance to the mean of own unit pixels.
    Awn,
}

impl Scripted {
    pub const ALL: [Scripted; 4] = [Scripted::Na, Scripted::R, Scripted::Ra, Scripted::Awn];

    pub fn name(self) -> &'static str {
        match self {
            Scripted::Na => "NA",
            Scripted::R => "R",
            Scripted::Ra => "RA",
            Scripted::Awn => "AWN",
        }
    }

    /// The player of a name, in any case (`"awn"`, `"AWN"`).
    pub fn from_name(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                let known: Vec<&str> = Self::ALL.iter().map(|s| s.name()).collect();
                format!("unknown player {name:?} (known: {})", known.join(", "))
            })
    }

    pub fn player(self, seed: u64) -> Box<dyn Player> {
        Box::new(ScriptedPlayer {
            kind: self,
            rng: Pcg64Mcg::seed_from_u64(seed),
        })
    }
}

struct ScriptedPlayer {
    kind: Scripted,
    rng: Pcg64Mcg,
}

impl ScriptedPlayer {
    fn random_point(&mut self, size: usize) -> Point {
        Point::new(
            self.rng.random_range(0..size as u32),
            self.rng.random_range(0..size as u32),
        )
    }
}

impl Player for ScriptedPlayer {
    fn name(&self) -> &str {
        self.kind.name()
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let size = obs.size;
        match self.kind {
            Scripted::Na => Action::no_op(),
            Scripted::R => {
                let function =
                    obs.available_actions[self.rng.random_range(0..obs.available_actions.len())];
                let p = self.random_point(size);
                match function {
                    FunctionId::NoOp => Action::no_op(),
                    FunctionId::SelectArmy => Action::select_army(),
                    FunctionId::SelectRect => {
                        let p2 = self.random_point(size);
                        Action::select_rect(p, p2)
                    }
                    FunctionId::AttackScreen => Action::attack_screen(p),
                    FunctionId::MoveScreen => Action::move_screen(p),
                }
            }
            Scripted::Ra => {
                if obs.is_available(FunctionId::AttackScreen) {
                    Action::attack_screen(self.random_point(size))
                } else if obs.is_available(FunctionId::SelectArmy) {
                    Action::select_army()
                } else {
                    Action::no_op()
                }
            }
            Scripted::Awn => {
                if !obs.is_available(FunctionId::AttackScreen) {
                    return if obs.is_available(FunctionId::SelectArmy) {
                        Action::select_army()
                    } else {
                        Action::no_op()
                    };
                }
                weakest_nearest(obs).map_or(Action::no_op(), Action::attack_screen)
            }
        }
    }
}

/// The enemy pixel with the fewest hit points; ties: nearest to the mean of own unit
/// pixels, then the first in row-major order.
pub fn weakest_nearest(obs: &Observation) -> Option<Point> {
    let size = obs.size;
    let player = obs.layer(Layer::PlayerRelative);
    let hp = obs.layer(Layer::UnitHitPoints);
    let (mut sum, mut n) = ((0.0f32, 0.0f32), 0.0f32);
    for (cell, &p) in player.iter().enumerate() {
        if p == PLAYER_SELF {
            sum.0 += (cell % size) as f32;
            sum.1 += (cell / size) as f32;
            n += 1.0;
        }
    }
    let mean = if n > 0.0 {
        (sum.0 / n, sum.1 / n)
    } else {
        (size as f32 / 2.0, size as f32 / 2.0)
    };
    let distance = |cell: usize| {
        let (x, y) = ((cell % size) as f32 - mean.0, (cell / size) as f32 - mean.1);
        x * x + y * y
    };
    (0..player.len())
        .filter(|&cell| player[cell] == PLAYER_ENEMY)
        .min_by(|&a, &b| hp[a].cmp(&hp[b]).then(distance(a).total_cmp(&distance(b))))
        .map(|cell| Point::new((cell % size) as u32, (cell / size) as u32))
}
