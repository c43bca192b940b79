//! `Env`: one simulation seen and driven as PySC2 would.

use std::sync::Arc;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use super::action::{Action, ActionError, FunctionId, Point};
use super::features::CompactState;
use super::reward::RewardScale;
use super::screen::{
    Camera, Layer, PLAYER_ENEMY, PixelMap, clear_feature_layers, draw_feature_layers,
    feature_layers,
};
use crate::scenario::{FeatureConfig, Scenario};
use crate::sim::{DamageEvent, EpisodeStatus, Order, Outcome, Side, Simulation, UnitState};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepType {
    First,
    Mid,
    Last,
}

#[derive(Debug, Clone)]
pub struct TimeStep {
    pub step_type: StepType,
    pub reward: f32,
    /// 1 during the episode, 0 on the last step.
    pub discount: f32,
    pub observation: Arc<Observation>,
    /// On the last step: how the episode ended.
    pub outcome: Option<Outcome>,
}

impl TimeStep {
    pub fn last(&self) -> bool {
        self.step_type == StepType::Last
    }

    /// The last step of an episode cut by the time limit, both sides still standing
    /// (Gymnasium's `truncated`); the outcome is then decided on health + shields.
    pub fn truncated(&self) -> bool {
        self.last() && self.observation.own_units > 0 && self.observation.enemy_units > 0
    }

    /// The last step of an episode that ended because a side had no units left
    /// (Gymnasium's `terminated`).
    pub fn terminated(&self) -> bool {
        self.last() && !self.truncated()
    }
}

/// What the agent sees after a step.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Screen size S.
    pub size: usize,
    /// PySC2's `feature_screen` (see [`feature_screen`](Self::feature_screen)); private
    /// so that, when `drawn`, its only non-zero cells are those `pixels` covers.
    feature_screen: Vec<u16>,
    pub available_actions: Vec<FunctionId>,
    /// Game loops played in this episode.
    pub game_loop: u32,
    pub own_units: u32,
    pub enemy_units: u32,
    /// The units on the field, in the order the pixel map refers to them.
    pub units: Vec<UnitState>,
    pixels: PixelMap,
    /// The layers are `pixels`' drawing of `units`: zero wherever no unit is.
    drawn: bool,
}

impl Observation {
    fn new(camera: &Camera, units: Vec<UnitState>, game_loop: u32) -> Self {
        let pixels = PixelMap::rasterise(camera, &units);
        let feature_screen = feature_layers(&pixels, &units);
        let mut observation = Self {
            size: camera.size,
            feature_screen,
            available_actions: Vec::with_capacity(FunctionId::ALL.len()),
            game_loop,
            own_units: 0,
            enemy_units: 0,
            units,
            pixels,
            drawn: true,
        };
        observation.summarise_units();
        observation
    }

    /// The observation of `units` in place of this one's (same camera), reusing its
    /// buffers: the same value as [`new`](Self::new) at a fraction of the work.
    fn redraw(&mut self, camera: &Camera, units: Vec<UnitState>, game_loop: u32) {
        clear_feature_layers(&self.pixels, &mut self.feature_screen);
        self.pixels.redraw(camera, &units);
        draw_feature_layers(&self.pixels, &units, &mut self.feature_screen);
        self.units = units;
        self.game_loop = game_loop;
        self.summarise_units();
    }

    /// The unit counts and the functions they make available.
    fn summarise_units(&mut self) {
        let own_units = self.units.iter().filter(|u| u.side == Side::Player).count() as u32;
        let any_selected = self
            .units
            .iter()
            .any(|u| u.side == Side::Player && u.selected);
        self.own_units = own_units;
        self.enemy_units = self.units.len() as u32 - own_units;
        self.available_actions.clear();
        self.available_actions
            .extend(FunctionId::ALL.into_iter().filter(|f| match f {
                FunctionId::NoOp | FunctionId::SelectRect => true,
                FunctionId::SelectArmy => own_units > 0,
                FunctionId::AttackScreen | FunctionId::MoveScreen => any_selected,
            }));
    }

    /// An observation rebuilt from its feature layers alone (e.g. ones that went to Python
    /// and back): no units, so [`unit_at`](Self::unit_at) finds none, but everything the
    /// scripted players read (layers, available actions) is there.
    pub fn from_layers(
        size: usize,
        feature_screen: Vec<u16>,
        available_actions: Vec<FunctionId>,
        game_loop: u32,
        own_units: u32,
        enemy_units: u32,
    ) -> Self {
        assert_eq!(
            feature_screen.len(),
            Layer::ALL.len() * size * size,
            "feature_screen holds every layer"
        );
        Self {
            size,
            feature_screen,
            available_actions,
            game_loop,
            own_units,
            enemy_units,
            units: Vec::new(),
            pixels: PixelMap::empty(size),
            drawn: false,
        }
    }

    /// `feature_screen` as bytes (values above 255 saturate; the shipped unit types stay
    /// below): what the Python package hands out as a `uint8` array.
    pub fn feature_bytes(&self) -> Vec<u8> {
        let mut bytes = vec![0; self.feature_screen.len()];
        self.write_nonzero_bytes(&mut bytes);
        bytes
    }

    /// [`feature_bytes`](Self::feature_bytes) into `out` (e.g. one env's rows of a stacked
    /// batch).
    pub fn write_feature_bytes(&self, out: &mut [u8]) {
        assert_eq!(out.len(), self.feature_screen.len(), "one byte per cell");
        if self.drawn {
            out.fill(0);
        }
        self.write_nonzero_bytes(out);
    }

    /// Writes every cell of `out` that may be non-zero. A drawn observation's layers are
    /// read only where a unit is: reading the whole screen (113 KB at 84x84) each step
    /// cost 16 envs stepped on one thread about 8% of their speed.
    fn write_nonzero_bytes(&self, out: &mut [u8]) {
        if self.drawn {
            let cells = self.size * self.size;
            for cell in self.pixels.covered_cells() {
                for layer in 0..Layer::ALL.len() {
                    let i = layer * cells + cell;
                    out[i] = saturated(self.feature_screen[i]);
                }
            }
        } else {
            for (byte, &value) in out.iter_mut().zip(&self.feature_screen) {
                *byte = saturated(value);
            }
        }
    }

    /// PySC2's `feature_screen`: `Layer::ALL.len()` layers of S x S, layer-major, each
    /// row-major `(y, x)` with the origin top-left.
    pub fn feature_screen(&self) -> &[u16] {
        &self.feature_screen
    }

    /// Which unit each pixel shows.
    pub fn pixels(&self) -> &PixelMap {
        &self.pixels
    }

    pub fn layer(&self, layer: Layer) -> &[u16] {
        let cells = self.size * self.size;
        &self.feature_screen[layer as usize * cells..(layer as usize + 1) * cells]
    }

    pub fn at(&self, layer: Layer, x: usize, y: usize) -> u16 {
        self.layer(layer)[y * self.size + x]
    }

    /// Whether this pixel shows an enemy (`player_relative`): where a click attacks one.
    pub fn shows_enemy_at(&self, p: Point) -> bool {
        self.at(Layer::PlayerRelative, p.x as usize, p.y as usize) == PLAYER_ENEMY
    }

    /// The unit a click on this pixel hits.
    pub fn unit_at(&self, p: Point) -> Option<&UnitState> {
        self.pixels
            .unit_at(p.x as usize, p.y as usize)
            .map(|i| &self.units[i])
    }

    pub fn is_available(&self, function: FunctionId) -> bool {
        self.available_actions.contains(&function)
    }

    /// 1.0 / 0.0 per function, in `FunctionId::ALL` order.
    pub fn available_mask(&self) -> Vec<f32> {
        FunctionId::ALL
            .iter()
            .map(|f| f32::from(self.is_available(*f)))
            .collect()
    }

    pub fn compact(&self, config: &FeatureConfig) -> CompactState {
        CompactState::from_layers(&self.feature_screen, self.size, config)
    }

    /// The network input (C x S x S, channel-major).
    pub fn feature_tensor(&self, config: &FeatureConfig) -> Vec<f32> {
        self.compact(config).to_tensor(config)
    }
}

fn saturated(value: u16) -> u8 {
    value.min(u16::from(u8::MAX)) as u8
}

pub struct Env {
    sim: Simulation,
    camera: Camera,
    scale: RewardScale,
    step_mul: u32,
    observation: Arc<Observation>,
    /// The observation before, redrawn as the next one once its last holder lets go.
    spare: Option<Arc<Observation>>,
    /// Army value (normalised) at the last observation.
    value: f32,
    /// The damage events of the step being played (the on-damage reward reads them).
    damage: Vec<DamageEvent>,
    /// The last step returned was `Last`: the next one starts an episode.
    episode_over: bool,
    /// No step has been taken in the current episode yet.
    fresh: bool,
}

impl Env {
    pub fn new(scenario: Scenario, seed: u64) -> Self {
        Self::from_simulation(Simulation::new(scenario, seed))
    }

    /// Wraps a simulation (e.g. one with hand-placed units, or without the built-in opponent).
    pub fn from_simulation(mut sim: Simulation) -> Self {
        let camera = Camera::of(sim.scenario());
        let scale = RewardScale::of(sim.scenario());
        let step_mul = sim.scenario().step_mul;
        let units = sim.units();
        let observation = Arc::new(Observation::new(&camera, units, sim.episode().game_loop));
        let value = scale.army_value(&observation.units);
        Self {
            sim,
            camera,
            scale,
            step_mul,
            observation,
            spare: None,
            value,
            damage: Vec::new(),
            episode_over: false,
            fresh: true,
        }
    }

    pub fn scenario(&self) -> &Scenario {
        self.sim.scenario()
    }

    pub fn simulation(&mut self) -> &mut Simulation {
        &mut self.sim
    }

    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    pub fn observation(&self) -> &Arc<Observation> {
        &self.observation
    }

    /// Starts an episode (a new random layout) and returns its first step.
    pub fn reset(&mut self) -> TimeStep {
        if !self.fresh {
            self.sim.reset();
        }
        self.start_episode()
    }

    /// The random stream's state when the current episode started (see
    /// [`reset_from`](Self::reset_from)).
    pub fn episode_rng(&self) -> &Pcg64Mcg {
        self.sim.episode_rng()
    }

    /// Starts an episode that plays, given the same actions, as the one whose
    /// [`episode_rng`](Self::episode_rng) this was, in this env or another of the same
    /// scenario: how a resumed training run restores the episodes it was playing.
    pub fn reset_from(&mut self, rng: Pcg64Mcg) -> TimeStep {
        self.sim.reset_from(rng);
        self.start_episode()
    }

    /// Starts an episode as the first one of `Env::new(scenario, seed)`: what a fresh env
    /// of that seed would play, given the same actions (Gymnasium's `reset(seed=...)`).
    pub fn reset_seeded(&mut self, seed: u64) -> TimeStep {
        self.reset_from(Pcg64Mcg::seed_from_u64(seed))
    }

    fn start_episode(&mut self) -> TimeStep {
        self.fresh = true;
        self.episode_over = false;
        self.observe();
        self.value = self.scale.army_value(&self.observation.units);
        self.sim.take_damage_events(&mut self.damage);
        TimeStep {
            step_type: StepType::First,
            reward: 0.0,
            discount: 1.0,
            observation: self.observation.clone(),
            outcome: None,
        }
    }

    /// Applies the action, plays `step_mul` game loops and observes. After a `Last` step
    /// it starts the next episode instead (and returns its `First` step). An invalid
    /// action is rejected and changes nothing.
    pub fn step(&mut self, action: &Action) -> Result<TimeStep, ActionError> {
        self.step_observed(action, &mut |_: &mut Simulation| {})
    }

    /// [`step`](Self::step), calling `after_loop` after each of the step's game loops.
    pub fn step_observed(
        &mut self,
        action: &Action,
        after_loop: &mut dyn FnMut(&mut Simulation),
    ) -> Result<TimeStep, ActionError> {
        if self.episode_over {
            return Ok(self.reset());
        }
        self.check_action(action)?;
        self.apply(action);
        self.fresh = false;
        let status = self.sim.advance_observed(self.step_mul, after_loop);
        self.observe();
        let value = self.scale.army_value(&self.observation.units);
        self.sim.take_damage_events(&mut self.damage);
        let mut reward = value - self.value + self.scale.damage_value(&self.damage);
        self.value = value;
        let outcome = match status {
            EpisodeStatus::Finished(outcome) => Some(outcome),
            EpisodeStatus::Running => None,
        };
        if let Some(outcome) = outcome {
            reward += self.scale.terminal(outcome);
            self.episode_over = true;
        }
        Ok(TimeStep {
            step_type: if outcome.is_some() {
                StepType::Last
            } else {
                StepType::Mid
            },
            reward,
            discount: f32::from(outcome.is_none()),
            observation: self.observation.clone(),
            outcome,
        })
    }

    fn observe(&mut self) {
        let units = self.sim.units();
        let game_loop = self.sim.episode().game_loop;
        let mut spare = self.spare.take();
        let next = match spare.as_mut().and_then(Arc::get_mut) {
            Some(observation) => {
                observation.redraw(&self.camera, units, game_loop);
                spare.expect("redrawn above")
            }
            None => Arc::new(Observation::new(&self.camera, units, game_loop)),
        };
        self.spare = Some(std::mem::replace(&mut self.observation, next));
    }

    pub fn check_action(&self, action: &Action) -> Result<(), ActionError> {
        let obs = &self.observation;
        if !obs.is_available(action.function) {
            let available = obs
                .available_actions
                .iter()
                .map(|f| format!("{} ({})", f.name(), f.id()))
                .collect::<Vec<_>>();
            return Err(ActionError::Unavailable {
                function: action.function,
                available: available.join(", "),
            });
        }
        let expected = action.function.points();
        if action.points.iter().take(expected).any(Option::is_none)
            || action.points.iter().skip(expected).any(Option::is_some)
        {
            return Err(ActionError::WrongArguments {
                function: action.function,
                expected,
            });
        }
        for p in action.points.iter().flatten() {
            if !self.camera.on_screen(p.x as i64, p.y as i64) {
                return Err(ActionError::OffScreen {
                    x: p.x,
                    y: p.y,
                    size: obs.size,
                });
            }
        }
        Ok(())
    }

    fn apply(&mut self, action: &Action) {
        let obs = self.observation.clone();
        let own = || obs.units.iter().filter(|u| u.side == Side::Player);
        let point = |i: usize| action.points[i].expect("validated");
        match action.function {
            FunctionId::NoOp => {}
            FunctionId::SelectArmy => {
                for u in own() {
                    self.select(u, true);
                }
            }
            FunctionId::SelectRect => {
                let (a, b) = (point(0), point(1));
                let mut hit = vec![false; obs.units.len()];
                for y in a.y.min(b.y)..=a.y.max(b.y) {
                    for x in a.x.min(b.x)..=a.x.max(b.x) {
                        if let Some(i) = obs.pixels.unit_at(x as usize, y as usize) {
                            hit[i] = true;
                        }
                    }
                }
                for (i, u) in obs.units.iter().enumerate() {
                    if u.side == Side::Player {
                        self.select(u, hit[i]);
                    }
                }
            }
            FunctionId::AttackScreen | FunctionId::MoveScreen => {
                let p = point(0);
                let ground = self.camera.pixel_centre(p.x as usize, p.y as usize);
                let order = match (action.function, obs.unit_at(p)) {
                    (FunctionId::MoveScreen, _) => Order::Move(ground),
                    (_, Some(target)) => Order::AttackUnit(target.entity),
                    (_, None) => Order::AttackMove(ground),
                };
                // One group order to the selection (a unit clicked on is left out of an
                // attack on itself).
                let selected: Vec<_> = own().filter(|u| u.selected).map(|u| u.entity).collect();
                self.sim
                    .order_group(&selected, order)
                    .expect("units of the current observation exist");
            }
        }
    }

    fn select(&mut self, unit: &UnitState, selected: bool) {
        self.sim
            .set_selected(unit.entity, selected)
            .expect("units of the current observation exist");
    }
}
