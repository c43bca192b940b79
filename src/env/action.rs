//! Actions as PySC2 has them: a function id plus screen-point arguments.

use serde::{Deserialize, Serialize};

/// The functions this environment offers, with PySC2's ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum FunctionId {
    NoOp = 0,
    SelectRect = 3,
    SelectArmy = 7,
    AttackScreen = 12,
    MoveScreen = 331,
}

impl FunctionId {
    pub const ALL: [FunctionId; 5] = [
        FunctionId::NoOp,
        FunctionId::SelectRect,
        FunctionId::SelectArmy,
        FunctionId::AttackScreen,
        FunctionId::MoveScreen,
    ];

    pub fn id(self) -> u16 {
        self as u16
    }

    /// Position in `ALL` (the network's function index).
    pub fn index(self) -> usize {
        Self::ALL
            .iter()
            .position(|f| *f == self)
            .expect("every function is in ALL")
    }

    pub fn from_id(id: u16) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.id() == id)
    }

    pub fn name(self) -> &'static str {
        match self {
            FunctionId::NoOp => "no_op",
            FunctionId::SelectRect => "select_rect",
            FunctionId::SelectArmy => "select_army",
            FunctionId::AttackScreen => "attack_screen",
            FunctionId::MoveScreen => "move_screen",
        }
    }

    /// PySC2's own name (`actions.FUNCTIONS.Attack_screen`): [`name`](Self::name) is the
    /// lower-case form the rest of this crate writes.
    pub fn pysc2_name(self) -> &'static str {
        match self {
            FunctionId::AttackScreen => "Attack_screen",
            FunctionId::MoveScreen => "Move_screen",
            other => other.name(),
        }
    }

    /// How many screen points the function takes (screen, then screen2).
    pub fn points(self) -> usize {
        match self {
            FunctionId::SelectRect => 2,
            FunctionId::AttackScreen | FunctionId::MoveScreen => 1,
            FunctionId::NoOp | FunctionId::SelectArmy => 0,
        }
    }
}

/// A screen pixel, `x` the column and `y` the row (origin top-left), as PySC2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Point {
    pub x: u32,
    pub y: u32,
}

impl Point {
    pub fn new(x: u32, y: u32) -> Self {
        Self { x, y }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Action {
    pub function: FunctionId,
    /// `screen` and `screen2`, as many as the function uses.
    pub points: [Option<Point>; 2],
}

impl Action {
    pub fn no_op() -> Self {
        Self {
            function: FunctionId::NoOp,
            points: [None, None],
        }
    }
    pub fn select_army() -> Self {
        Self {
            function: FunctionId::SelectArmy,
            points: [None, None],
        }
    }
    pub fn select_rect(screen: Point, screen2: Point) -> Self {
        Self {
            function: FunctionId::SelectRect,
            points: [Some(screen), Some(screen2)],
        }
    }
    pub fn attack_screen(screen: Point) -> Self {
        Self {
            function: FunctionId::AttackScreen,
            points: [Some(screen), None],
        }
    }
    pub fn move_screen(screen: Point) -> Self {
        Self {
            function: FunctionId::MoveScreen,
            points: [Some(screen), None],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ActionError {
    #[error("function {} ({}) is not available now (available: {available})", .function.name(), .function.id())]
    Unavailable {
        function: FunctionId,
        available: String,
    },
    #[error("point ({x}, {y}) is off the {size}x{size} screen")]
    OffScreen { x: u32, y: u32, size: usize },
    #[error("function {} takes {expected} screen point(s)", .function.name())]
    WrongArguments {
        function: FunctionId,
        expected: usize,
    },
}
