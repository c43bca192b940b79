//! [`SmacEnv`]: SMAC's `StarCraft2Env` over one simulation, as `starcraft2.py` (oxwhirl/smac
//! at d6aab33) defines it: one agent per player unit, its actions and their availability,
//! the observation and state vectors, the shaped reward, the episode's end and statistics.

use std::collections::HashMap;

use bevy::math::Vec2;
use bevy::prelude::Entity;

use super::maps::{MAP_SIZE, SmacMap};
use crate::scenario::Scenario;
use crate::sim::{Order, Side, Simulation, UnitState, group_goals_on_map};

/// `StarCraft2Env`'s keyword arguments that shape observations, state and reward, with
/// SMAC's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmacOptions {
    pub step_mul: u32,
    pub move_amount: f32,
    pub continuing_episode: bool,
    pub obs_all_health: bool,
    pub obs_own_health: bool,
    pub obs_last_action: bool,
    pub obs_instead_of_state: bool,
    pub state_last_action: bool,
    pub state_timestep_number: bool,
    pub reward_sparse: bool,
    pub reward_only_positive: bool,
    pub reward_death_value: f32,
    pub reward_win: f32,
    pub reward_defeat: f32,
    pub reward_negative_scale: f32,
    pub reward_scale: bool,
    pub reward_scale_rate: f32,
}

impl Default for SmacOptions {
    fn default() -> Self {
        Self {
            step_mul: 8,
            move_amount: 2.0,
            continuing_episode: false,
            obs_all_health: true,
            obs_own_health: true,
            obs_last_action: false,
            obs_instead_of_state: false,
            state_last_action: true,
            state_timestep_number: false,
            reward_sparse: false,
            reward_only_positive: true,
            reward_death_value: 10.0,
            reward_win: 200.0,
            reward_defeat: 0.0,
            reward_negative_scale: 0.5,
            reward_scale: true,
            reward_scale_rate: 20.0,
        }
    }
}

impl SmacOptions {
    /// Whether the options can be played: a step of 1 to 10,000 game loops, moves of a
    /// positive length.
    pub fn check(&self) -> Result<(), String> {
        let (step_mul, move_amount) = (self.step_mul, self.move_amount);
        if !(1..=10_000).contains(&step_mul) {
            return Err(format!("step_mul {step_mul} is out of range (1 to 10000)"));
        }
        if !(move_amount.is_finite() && move_amount > 0.0) {
            return Err(format!("move_amount {move_amount} must be positive"));
        }
        Ok(())
    }
}

/// SMAC's fixed ranges (`unit_sight_range`, `unit_shoot_range`), centre to centre.
pub const SIGHT_RANGE: f32 = 9.0;
pub const SHOOT_RANGE: f32 = 6.0;
/// No-op, stop, and the four moves come before the attacks.
pub const N_ACTIONS_NO_ATTACK: usize = 6;
const N_ACTIONS_MOVE: usize = 4;

/// A rejected step: nothing was ordered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SmacActionError {
    #[error("{given} actions given: need one per agent ({agents})")]
    WrongCount { given: usize, agents: usize },
    #[error("agent {agent}: action {action} does not exist (actions are 0 to {})", .n_actions - 1)]
    OutOfRange {
        agent: usize,
        action: usize,
        n_actions: usize,
    },
    #[error("agent {agent} cannot perform action {action} now (available: {available:?})")]
    Unavailable {
        agent: usize,
        action: usize,
        available: Vec<usize>,
    },
    #[error("the episode has ended: call reset")]
    EpisodeOver,
}

/// What `step` returns besides the reward: SMAC's `info` and `terminated`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmacStep {
    pub reward: f32,
    pub terminated: bool,
    pub battle_won: bool,
    pub dead_allies: usize,
    pub dead_enemies: usize,
    /// The episode ran out of steps (SMAC reports it only with `continuing_episode`).
    pub episode_limit: bool,
}

/// `get_stats()`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SmacStats {
    pub battles_won: u32,
    pub battles_game: u32,
    /// Episodes that hit the step limit (SMAC's `battles_draw` and `timeouts`).
    pub timeouts: u32,
}

impl SmacStats {
    pub fn win_rate(&self) -> f64 {
        if self.battles_game == 0 {
            0.0
        } else {
            f64::from(self.battles_won) / f64::from(self.battles_game)
        }
    }
}

/// Several envs' statistics as one env's would read.
impl std::iter::Sum for SmacStats {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::default(), |total, s| Self {
            battles_won: total.battles_won + s.battles_won,
            battles_game: total.battles_game + s.battles_game,
            timeouts: total.timeouts + s.timeouts,
        })
    }
}

/// A living unit as SMAC's vectors read it, in SMAC's map coordinates.
#[derive(Debug, Clone, Copy)]
struct Seen {
    position: Vec2,
    health: f32,
    health_max: f32,
    shield: f32,
    shield_max: f32,
    /// Game loops until the weapon is ready.
    cooldown: f32,
    max_cooldown: f32,
    /// Its unit type's one-hot bit (maps with type bits).
    type_bit: Option<usize>,
}

impl Seen {
    fn of(unit: &UnitState, origin: Vec2, type_bit: Option<usize>) -> Self {
        Self {
            position: unit.position + origin,
            health: unit.health.current.max(0.0),
            health_max: unit.health.max,
            shield: unit.shields.current.max(0.0),
            shield_max: unit.shields.max,
            cooldown: unit.weapon_cooldown.max(0.0),
            max_cooldown: max_cooldown(&unit.unit_type.name),
            type_bit,
        }
    }

    fn life(&self) -> f32 {
        self.health + self.shield
    }
}

/// `unit_max_cooldown`: SMAC's divisor of the weapon cooldown in the state, by unit type.
fn max_cooldown(unit_type: &str) -> f32 {
    match unit_type {
        "Marine" => 15.0,
        "Marauder" => 25.0,
        "Stalker" => 35.0,
        "Zealot" => 22.0,
        "Colossus" => 24.0,
        "Hydralisk" => 10.0,
        "Zergling" => 11.0,
        "Baneling" => 1.0,
        _ => 15.0,
    }
}

/// One agent per player unit on a SMAC map, against the built-in opponent.
pub struct SmacEnv {
    sim: Simulation,
    map: &'static SmacMap,
    options: SmacOptions,
    origin: Vec2,
    /// Agent i's and enemy j's units, fixed at the episode's start.
    agents: Vec<Entity>,
    enemies: Vec<Entity>,
    /// Each unit's slot: `(side, index)`.
    slots: HashMap<Entity, (Side, usize)>,
    /// Now; `None`: dead.
    allies_now: Vec<Option<Seen>>,
    enemies_now: Vec<Option<Seen>>,
    /// Health + shields at the step before (the reward's deltas), and who has died.
    previous_ally_life: Vec<f32>,
    previous_enemy_life: Vec<f32>,
    ally_dead: Vec<bool>,
    enemy_dead: Vec<bool>,
    /// Each agent's last action (`None` before its first).
    last_action: Vec<Option<usize>>,
    episode_steps: u32,
    terminated: bool,
    /// The simulation's current episode has not been played yet (the first `reset` uses it).
    fresh: bool,
    max_reward: f32,
    stats: SmacStats,
}

impl SmacEnv {
    pub fn new(map: &'static SmacMap, seed: u64, options: SmacOptions) -> Self {
        Self::with_scenario(map, map.scenario(), seed, options)
            .expect("a map's own scenario has its armies")
    }

    /// On a scenario of the map's own (e.g. with a changed unit type or mechanics), whose
    /// armies have the map's fixed sizes.
    pub fn with_scenario(
        map: &'static SmacMap,
        scenario: Scenario,
        seed: u64,
        options: SmacOptions,
    ) -> Result<Self, String> {
        let fixed = |army: &crate::scenario::Army, n: usize| {
            matches!(army.count, crate::scenario::Count::Fixed(_)) && army.max_units() as usize == n
        };
        if !fixed(&scenario.player, map.n_agents) || !fixed(&scenario.enemy, map.n_enemies) {
            return Err(format!(
                "scenario {} does not have {}'s armies: {} agents and {} enemies, fixed",
                scenario.name, map.name, map.n_agents, map.n_enemies
            ));
        }
        let enemy = &scenario.enemy;
        let enemy_life: f32 = (enemy.roster(enemy.count.max()).iter())
            .map(|u| u.hp + u.shields)
            .sum();
        let max_reward =
            map.n_enemies as f32 * options.reward_death_value + options.reward_win + enemy_life;
        let mut env = Self {
            sim: Simulation::new(scenario, seed),
            map,
            options,
            origin: Vec2::from(map.origin),
            agents: Vec::new(),
            enemies: Vec::new(),
            slots: HashMap::new(),
            allies_now: Vec::new(),
            enemies_now: Vec::new(),
            previous_ally_life: Vec::new(),
            previous_enemy_life: Vec::new(),
            ally_dead: Vec::new(),
            enemy_dead: Vec::new(),
            last_action: Vec::new(),
            episode_steps: 0,
            terminated: false,
            fresh: true,
            max_reward,
            stats: SmacStats::default(),
        };
        env.init_units();
        Ok(env)
    }

    pub fn map(&self) -> &'static SmacMap {
        self.map
    }

    pub fn options(&self) -> &SmacOptions {
        &self.options
    }

    pub fn n_agents(&self) -> usize {
        self.map.n_agents
    }

    pub fn n_enemies(&self) -> usize {
        self.map.n_enemies
    }

    /// `get_total_actions()`.
    pub fn n_actions(&self) -> usize {
        N_ACTIONS_NO_ATTACK + self.map.n_enemies
    }

    pub fn episode_limit(&self) -> u32 {
        self.map.episode_limit
    }

    pub fn episode_steps(&self) -> u32 {
        self.episode_steps
    }

    pub fn stats(&self) -> SmacStats {
        self.stats
    }

    /// The simulation (to read or record what SMAC's vectors leave out).
    pub fn simulation(&mut self) -> &mut Simulation {
        &mut self.sim
    }

    /// Starts a new episode (the first call plays the episode the simulation began with).
    pub fn reset(&mut self) {
        if !self.fresh {
            self.sim.reset();
        }
        self.fresh = false;
        self.init_units();
    }

    /// Agents as SMAC numbers them, sorted by unit type (as the map defines the agents'
    /// types), then x, then y; enemies in the order the map created them (SMAC keeps the
    /// engine's order, which is creation order as far as anyone has recorded it).
    fn init_units(&mut self) {
        let units = self.sim.units();
        let mut allies: Vec<&UnitState> = units.iter().filter(|u| u.side == Side::Player).collect();
        let kind = |u: &UnitState| self.map.type_bit(&u.unit_type.name, true);
        allies.sort_by(|a, b| {
            (kind(a).cmp(&kind(b)))
                .then(a.position.x.total_cmp(&b.position.x))
                .then(a.position.y.total_cmp(&b.position.y))
        });
        self.agents = allies.iter().map(|u| u.entity).collect();
        self.enemies = (units.iter())
            .filter(|u| u.side == Side::Enemy)
            .map(|u| u.entity)
            .collect();
        self.slots = (self.agents.iter().enumerate())
            .map(|(i, e)| (*e, (Side::Player, i)))
            .chain(
                self.enemies
                    .iter()
                    .enumerate()
                    .map(|(j, e)| (*e, (Side::Enemy, j))),
            )
            .collect();
        self.read_units(&units);
        self.previous_ally_life = self.lives(Side::Player);
        self.previous_enemy_life = self.lives(Side::Enemy);
        self.ally_dead = vec![false; self.agents.len()];
        self.enemy_dead = vec![false; self.enemies.len()];
        self.last_action = vec![None; self.agents.len()];
        self.episode_steps = 0;
        self.terminated = false;
    }

    fn read_units(&mut self, units: &[UnitState]) {
        self.allies_now = vec![None; self.agents.len()];
        self.enemies_now = vec![None; self.enemies.len()];
        for unit in units {
            let seen = |ally| {
                let bit = self.map.type_bit(&unit.unit_type.name, ally);
                Some(Seen::of(unit, self.origin, bit))
            };
            match self.slots.get(&unit.entity) {
                Some((Side::Player, i)) => self.allies_now[*i] = seen(true),
                Some((Side::Enemy, j)) => self.enemies_now[*j] = seen(false),
                None => {}
            }
        }
    }

    fn lives(&self, side: Side) -> Vec<f32> {
        let now = match side {
            Side::Player => &self.allies_now,
            Side::Enemy => &self.enemies_now,
        };
        now.iter().map(|u| u.map_or(0.0, |u| u.life())).collect()
    }

    /// `can_move`: the point half a move away, truncated to its cell as Python's `int`
    /// does, is on the map and pathable (the scenario's rectangle).
    fn can_move(&self, position: Vec2, step: Vec2) -> bool {
        let probe = position + step * (self.options.move_amount / 2.0);
        let cell = Vec2::new(probe.x.trunc(), probe.y.trunc());
        let scenario = self.sim.scenario();
        let far = self.origin + Vec2::new(scenario.map_width, scenario.map_height);
        let on_map = cell.cmpge(Vec2::ZERO).all() && cell.cmplt(Vec2::splat(MAP_SIZE)).all();
        on_map && cell.cmpge(self.origin).all() && cell.cmplt(far).all()
    }

    /// `get_avail_agent_actions(agent)`: 1 where the action may be taken now.
    pub fn avail_agent_actions(&self, agent: usize) -> Vec<bool> {
        let mut avail = vec![false; self.n_actions()];
        let Some(unit) = self.allies_now[agent] else {
            avail[0] = true;
            return avail;
        };
        avail[1] = true;
        for (m, direction) in DIRECTIONS.iter().enumerate() {
            avail[2 + m] = self.can_move(unit.position, *direction);
        }
        for (j, enemy) in self.enemies_now.iter().enumerate() {
            if let Some(enemy) = enemy {
                avail[N_ACTIONS_NO_ATTACK + j] =
                    unit.position.distance(enemy.position) <= SHOOT_RANGE;
            }
        }
        avail
    }

    /// Whether `actions` (one per agent) may be taken now, as [`step`](Self::step) checks
    /// them.
    pub fn check_actions(&self, actions: &[usize]) -> Result<(), SmacActionError> {
        if self.terminated {
            return Err(SmacActionError::EpisodeOver);
        }
        let (agents, n_actions) = (self.n_agents(), self.n_actions());
        if actions.len() != agents {
            return Err(SmacActionError::WrongCount {
                given: actions.len(),
                agents,
            });
        }
        for (agent, &action) in actions.iter().enumerate() {
            if action >= n_actions {
                return Err(SmacActionError::OutOfRange {
                    agent,
                    action,
                    n_actions,
                });
            }
            let avail = self.avail_agent_actions(agent);
            if !avail[action] {
                return Err(SmacActionError::Unavailable {
                    agent,
                    action,
                    available: (0..n_actions).filter(|a| avail[*a]).collect(),
                });
            }
        }
        Ok(())
    }

    /// Checks every action first, then orders each agent's unit and plays `step_mul` game
    /// loops.
    pub fn step(&mut self, actions: &[usize]) -> Result<SmacStep, SmacActionError> {
        self.check_actions(actions)?;
        for (agent, &action) in actions.iter().enumerate() {
            self.last_action[agent] = Some(action);
            if let Some(order) = self.order_for(agent, action) {
                self.sim
                    .order(self.agents[agent], order)
                    .expect("an available action orders a living unit");
            }
        }
        self.sim.advance(self.options.step_mul);
        self.episode_steps += 1;
        let units = self.sim.units();
        self.read_units(&units);
        Ok(self.settle())
    }

    /// The order an available action gives (`get_agent_action`); none for the no-op.
    fn order_for(&self, agent: usize, action: usize) -> Option<Order> {
        let unit = self.allies_now[agent]?;
        match action {
            0 => None,
            1 => Some(Order::Idle),
            2..=5 => {
                // SC2 sends a point beyond the pathable ground to its edge.
                let own = unit.position - self.origin;
                let to = own + DIRECTIONS[action - 2] * self.options.move_amount;
                let radius = self.sim.scenario().player.unit.radius;
                let goal = group_goals_on_map(&[(own, radius)], to, self.sim.scenario())[0];
                Some(Order::Move(goal))
            }
            _ => Some(Order::AttackUnit(
                self.enemies[action - N_ACTIONS_NO_ATTACK],
            )),
        }
    }

    /// The step's reward, end and statistics (`reward_battle`, `update_units`, `step`).
    fn settle(&mut self) -> SmacStep {
        let mut reward = self.reward_battle();
        let dead_allies = self.allies_now.iter().filter(|u| u.is_none()).count();
        let dead_enemies = self.enemies_now.iter().filter(|u| u.is_none()).count();
        let (allies_alive, enemies_alive) = (
            self.agents.len() - dead_allies,
            self.enemies.len() - dead_enemies,
        );
        let mut step = SmacStep {
            reward: 0.0,
            terminated: false,
            battle_won: false,
            dead_allies,
            dead_enemies,
            episode_limit: false,
        };
        let options = self.options;
        let ended = allies_alive == 0 || enemies_alive == 0;
        if ended {
            step.terminated = true;
            self.stats.battles_game += 1;
            if allies_alive > 0 {
                self.stats.battles_won += 1;
                step.battle_won = true;
                reward = if options.reward_sparse {
                    1.0
                } else {
                    reward + options.reward_win
                };
            } else if enemies_alive > 0 {
                reward = if options.reward_sparse {
                    -1.0
                } else {
                    reward + options.reward_defeat
                };
            }
        } else if self.episode_steps >= self.map.episode_limit {
            step.terminated = true;
            step.episode_limit = options.continuing_episode;
            self.stats.battles_game += 1;
            self.stats.timeouts += 1;
        }
        if options.reward_scale {
            reward /= self.max_reward / options.reward_scale_rate;
        }
        self.terminated = step.terminated;
        step.reward = reward;
        step
    }

    /// `reward_battle`: damage dealt and kills, less (unless only positive) damage taken.
    fn reward_battle(&mut self) -> f32 {
        let options = self.options;
        let (ally_life, enemy_life) = (self.lives(Side::Player), self.lives(Side::Enemy));
        let (ally_damage, ally_deaths) = losses(
            &self.previous_ally_life,
            &ally_life,
            &self.allies_now,
            &mut self.ally_dead,
        );
        let (enemy_damage, enemy_deaths) = losses(
            &self.previous_enemy_life,
            &enemy_life,
            &self.enemies_now,
            &mut self.enemy_dead,
        );
        self.previous_ally_life = ally_life;
        self.previous_enemy_life = enemy_life;
        let neg_scale = options.reward_negative_scale;
        let mut delta_deaths = enemy_deaths as f32 * options.reward_death_value;
        if !options.reward_only_positive {
            delta_deaths -= ally_deaths as f32 * options.reward_death_value * neg_scale;
        }
        if options.reward_sparse {
            0.0
        } else if options.reward_only_positive {
            // abs: shield regeneration alone would make it negative.
            (enemy_damage + delta_deaths).abs()
        } else {
            enemy_damage + delta_deaths - neg_scale * ally_damage
        }
    }

    fn enemy_feats(&self) -> usize {
        let mut n = 4 + self.map.unit_type_bits;
        if self.options.obs_all_health {
            n += 1 + self.map.shield_bits_enemy();
        }
        n
    }

    fn ally_feats(&self) -> usize {
        let mut n = 4 + self.map.unit_type_bits;
        if self.options.obs_all_health {
            n += 1 + self.map.shield_bits_ally();
        }
        if self.options.obs_last_action {
            n += self.n_actions();
        }
        n
    }

    fn own_feats(&self) -> usize {
        let own_health = self.options.obs_own_health || self.options.obs_all_health;
        self.map.unit_type_bits
            + if own_health {
                1 + self.map.shield_bits_ally()
            } else {
                0
            }
    }

    /// `get_obs_size()`.
    pub fn obs_size(&self) -> usize {
        N_ACTIONS_MOVE
            + self.n_enemies() * self.enemy_feats()
            + (self.n_agents() - 1) * self.ally_feats()
            + self.own_feats()
    }

    /// `get_state_size()`.
    pub fn state_size(&self) -> usize {
        if self.options.obs_instead_of_state {
            return self.obs_size() * self.n_agents();
        }
        let bits = self.map.unit_type_bits;
        let mut size = self.n_agents() * (4 + self.map.shield_bits_ally() + bits)
            + self.n_enemies() * (3 + self.map.shield_bits_enemy() + bits);
        if self.options.state_last_action {
            size += self.n_agents() * self.n_actions();
        }
        if self.options.state_timestep_number {
            size += 1;
        }
        size
    }

    /// `get_obs_agent(agent)`, written into `out` (`obs_size()` long): all zeros for a dead
    /// agent.
    pub fn write_obs_agent(&self, agent: usize, out: &mut [f32]) {
        out.fill(0.0);
        let Some(me) = self.allies_now[agent] else {
            return;
        };
        let options = self.options;
        let avail = self.avail_agent_actions(agent);
        let (enemy_feats, ally_feats) = (self.enemy_feats(), self.ally_feats());
        for m in 0..N_ACTIONS_MOVE {
            out[m] = f32::from(u8::from(avail[2 + m]));
        }
        let bits = self.map.unit_type_bits;
        // Distance, offsets, health, shields and type bits; returns where they end.
        let seen = |other: &Seen, row: &mut [f32], shields: usize| -> usize {
            let offset = other.position - me.position;
            row[1] = offset.length() / SIGHT_RANGE;
            row[2] = offset.x / SIGHT_RANGE;
            row[3] = offset.y / SIGHT_RANGE;
            let mut ind = 4;
            if options.obs_all_health {
                row[ind] = other.health / other.health_max;
                ind += 1;
                if shields > 0 {
                    row[ind] = shield_fraction(other);
                    ind += 1;
                }
            }
            if let Some(bit) = other.type_bit {
                row[ind + bit] = 1.0;
            }
            ind + bits
        };
        let enemies = &mut out[N_ACTIONS_MOVE..N_ACTIONS_MOVE + self.n_enemies() * enemy_feats];
        for (j, row) in enemies.chunks_mut(enemy_feats).enumerate() {
            if let Some(enemy) = self.enemies_now[j].filter(|e| visible(&me, e)) {
                row[0] = f32::from(u8::from(avail[N_ACTIONS_NO_ATTACK + j]));
                seen(&enemy, row, self.map.shield_bits_enemy());
            }
        }
        let start = N_ACTIONS_MOVE + self.n_enemies() * enemy_feats;
        let allies = &mut out[start..start + (self.n_agents() - 1) * ally_feats];
        let others = (0..self.n_agents()).filter(|a| *a != agent);
        for (row, other) in allies.chunks_mut(ally_feats).zip(others) {
            if let Some(ally) = self.allies_now[other].filter(|a| visible(&me, a)) {
                row[0] = 1.0;
                let ind = seen(&ally, row, self.map.shield_bits_ally());
                if options.obs_last_action
                    && let Some(action) = self.last_action[other]
                {
                    row[ind + action] = 1.0;
                }
            }
        }
        let own = &mut out[start + (self.n_agents() - 1) * ally_feats..];
        let mut ind = 0;
        if options.obs_own_health || options.obs_all_health {
            own[0] = me.health / me.health_max;
            ind = 1;
            if self.map.shield_bits_ally() > 0 {
                own[1] = shield_fraction(&me);
                ind = 2;
            }
        }
        if let Some(bit) = me.type_bit {
            own[ind + bit] = 1.0;
        }
    }

    /// Every agent's observation, agent by agent (`get_obs()`, flattened).
    pub fn obs(&self) -> Vec<f32> {
        let size = self.obs_size();
        let mut out = vec![0.0; size * self.n_agents()];
        self.write_obs(&mut out);
        out
    }

    /// [`obs`](Self::obs) into `out` (`n_agents * obs_size` long).
    pub fn write_obs(&self, out: &mut [f32]) {
        let size = self.obs_size();
        for (agent, row) in out.chunks_mut(size).enumerate() {
            self.write_obs_agent(agent, row);
        }
    }

    /// `get_state()`.
    pub fn state(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.state_size()];
        self.write_state(&mut out);
        out
    }

    /// [`state`](Self::state) into `out` (`state_size()` long).
    pub fn write_state(&self, out: &mut [f32]) {
        out.fill(0.0);
        if self.options.obs_instead_of_state {
            self.write_obs(out);
            return;
        }
        let bits = self.map.unit_type_bits;
        let (ally_shields, enemy_shields) =
            (self.map.shield_bits_ally(), self.map.shield_bits_enemy());
        let ally_feats = 4 + ally_shields + bits;
        let enemy_feats = 3 + enemy_shields + bits;
        let allies_end = self.n_agents() * ally_feats;
        let ally_rows = out[..allies_end].chunks_mut(ally_feats);
        for (row, ally) in ally_rows.zip(&self.allies_now) {
            if let Some(ally) = ally {
                let cooldown = ally.cooldown / ally.max_cooldown;
                write_state_row(row, ally, Some(cooldown), ally_shields > 0, bits);
            }
        }
        let enemies_end = allies_end + self.n_enemies() * enemy_feats;
        let enemy_rows = out[allies_end..enemies_end].chunks_mut(enemy_feats);
        for (row, enemy) in enemy_rows.zip(&self.enemies_now) {
            if let Some(enemy) = enemy {
                write_state_row(row, enemy, None, enemy_shields > 0, bits);
            }
        }
        let mut end = enemies_end;
        if self.options.state_last_action {
            let n_actions = self.n_actions();
            for (agent, action) in self.last_action.iter().enumerate() {
                if let Some(action) = action {
                    out[end + agent * n_actions + action] = 1.0;
                }
            }
            end += self.n_agents() * n_actions;
        }
        if self.options.state_timestep_number {
            out[end] = self.episode_steps as f32 / self.map.episode_limit as f32;
        }
    }
}

/// One side's losses this step, SMAC's way: the health + shields its units lost (a unit
/// that died: all it had), and how many died; the dead are marked and count no more.
fn losses(before: &[f32], now: &[f32], units: &[Option<Seen>], dead: &mut [bool]) -> (f32, u32) {
    let (mut damage, mut deaths) = (0.0, 0);
    for (i, was_dead) in dead.iter_mut().enumerate() {
        if *was_dead {
            continue;
        }
        if units[i].is_none() {
            *was_dead = true;
            deaths += 1;
            damage += before[i];
        } else {
            damage += before[i] - now[i];
        }
    }
    (damage, deaths)
}

/// North, south, east, west: SMAC's moves 2 to 5 (north is +y).
const DIRECTIONS: [Vec2; 4] = [Vec2::Y, Vec2::NEG_Y, Vec2::X, Vec2::NEG_X];

/// Within sight: strictly closer than the sight range (SMAC's `dist < sight_range`).
fn visible(me: &Seen, other: &Seen) -> bool {
    me.position.distance(other.position) < SIGHT_RANGE
}

/// A unit's row of the state: health, the cooldown (allies only), the position from the
/// map's centre, the shield (where the side has shields), SMAC's type bits in the last
/// `bits` columns.
fn write_state_row(
    row: &mut [f32],
    unit: &Seen,
    cooldown: Option<f32>,
    shields: bool,
    bits: usize,
) {
    let relative = (unit.position - Vec2::splat(MAP_SIZE / 2.0)) / MAP_SIZE;
    let values = std::iter::once(unit.health / unit.health_max)
        .chain(cooldown)
        .chain([relative.x, relative.y])
        .chain(shields.then(|| shield_fraction(unit)));
    for (cell, value) in row.iter_mut().zip(values) {
        *cell = value;
    }
    if let Some(bit) = unit.type_bit {
        let columns = row.len();
        row[columns - bits + bit] = 1.0;
    }
}

fn shield_fraction(unit: &Seen) -> f32 {
    if unit.shield_max > 0.0 {
        unit.shield / unit.shield_max
    } else {
        0.0
    }
}
