//! The training loop: acting in a `VecEnv`, storing transitions, learning batches,
//! target copies, metrics, checkpoints and a final evaluation.
//!
//! The algorithm, with the function that does each step:
//!
//! ```text
//! Q, Q_target <- a fresh network (QNetwork::new), copied        Learner::new
//! for each round of the environments, until `steps` env steps:  Trainer::step
//!     epsilon <- schedule(step) (1 during the random warm-up)  ExplorationConfig::epsilon
//!     per env: a <- greedy a by the rule (Q chooses,           Policy::act, GreedyRule::choose
//!              Q_target values), or random with prob. epsilon
//!     step every env; store (s, a, R, s', available(s'), done)  NStepBuffer::push,
//!         with R the n-step return                              ReplayMemory::push
//!     for each multiple of `train_every` passed:                learn_due, crossed
//!         batch, weights <- prioritized sample (beta annealed)  ReplayMemory::sample
//!         a' <- greedy in s' by the same rule                   Learner::learn
//!         y  <- R + gamma^n (1 - done) mean_d m'_d Q_target_d(s', a'_d)
//!         loss <- sum_d mean over users of w m_d Huber(y - Q_d(s, a_d))  component_loss
//!         Adam step on loss; priorities <- mean_d |y - Q_d|     ReplayMemory::update_priorities
//!     at each multiple of `target_update` passed: Q_target <- Q  Learner::update_target
//!     at each multiple of `checkpoint_every`: the networks, and  Trainer::checkpoint,
//!         all that resuming needs                               resume::write
//! evaluate the greedy policy                                    Trainer::evaluate
//! ```

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use burn::module::Module;
use burn::tensor::Device;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::action::ComponentAction;
use super::action::available_bits;
use super::config::LearningConfig;
use super::config::TrainConfig;
use super::learner::Learner;
use super::metrics::{EpisodeContext, EpisodeTally, MetricsRow};
use super::network::QNetwork;
use super::policy::{Decision, DqnPlayer, Exploration, InputSpec, Policy};
use super::replay::{NStepBuffer, ReplayMemory, Transition};
use super::resume::{self, LaneState, ResumeFiles, TrainerState};
use super::run::{
    self, CONFIG_FILE, CheckpointInfo, EVAL_FILE, METRICS_FILE, Model, RunConfig, save_checkpoint,
};
use crate::env::{Env, Observation, SparseState, TimeStep, VecEnv, env_seed};
use crate::eval::{self, EvalRow};
use crate::scenario::Scenario;
use crate::sim::Outcome;

pub struct TrainOptions {
    /// Scenarios as given on the command line (for the record) and as loaded.
    pub scenario_names: Vec<String>,
    pub scenarios: Vec<Scenario>,
    pub steps: u64,
    pub seed: u64,
    pub preset: String,
    pub config: TrainConfig,
    pub init_from: Option<PathBuf>,
    /// Run directory; `None` trains without writing anything (benchmarks).
    pub out: Option<PathBuf>,
    pub threads: usize,
    /// The training device, autodiff enabled.
    pub device: Device,
}

impl TrainOptions {
    /// Each training scenario's hash as resolved (unit statistics included): what tells
    /// a resume that a scenario file changed since the run started.
    pub fn scenario_hashes(&self) -> Vec<String> {
        self.scenarios
            .iter()
            .map(crate::recording::scenario_hash)
            .collect()
    }

    /// What the run directory's `config.toml` records for these options (at least one
    /// scenario needed).
    pub fn run_config(&self) -> RunConfig {
        let features = self.scenarios[0].features.clone();
        RunConfig {
            scenarios: self.scenario_names.clone(),
            steps: self.steps,
            seed: self.seed,
            preset: self.preset.clone(),
            init_from: self.init_from.clone(),
            channels: crate::env::channels(&features),
            features,
            train: self.config.clone(),
        }
    }
}

struct Lane {
    scenario: usize,
    /// The player's units when the current episode started.
    units: u32,
    observation: Arc<Observation>,
    state: Arc<SparseState>,
    tally: EpisodeTally,
    pending: NStepBuffer,
    /// The episode's actions so far: with the episode's start, what a resumed run plays
    /// again to stand where this one stood.
    actions: Vec<ComponentAction>,
}

impl Lane {
    fn start(
        scenario: usize,
        first: TimeStep,
        input: &InputSpec,
        learning: &LearningConfig,
    ) -> Self {
        Self {
            scenario,
            units: first.observation.own_units,
            state: Arc::new(SparseState::from_compact(
                &first.observation.compact(&input.features),
            )),
            observation: first.observation,
            tally: EpisodeTally::default(),
            pending: NStepBuffer::new(learning.n_step, learning.discount),
            actions: Vec::new(),
        }
    }

    /// One step taken with `action`: the transitions it completes; then the lane stands
    /// in the step's state (unless the episode ended: the caller starts the next one).
    fn advance(
        &mut self,
        action: ComponentAction,
        step: TimeStep,
        next_state: Arc<SparseState>,
    ) -> Vec<Transition> {
        let complete = self.pending.push(
            self.state.clone(),
            action,
            step.reward,
            &next_state,
            available_bits(&step.observation.available_actions),
            step.last(),
        );
        self.actions.push(action);
        self.observation = step.observation;
        self.state = next_state;
        complete
    }

    /// The lane as a resumable checkpoint keeps it.
    fn saved(&self, env: &Env) -> LaneState {
        LaneState {
            scenario: self.scenario,
            units: self.units,
            episode_rng: env.episode_rng().clone(),
            actions: self.actions.clone(),
            tally: self.tally.clone(),
            state_hash: resume::state_hash(&self.state),
        }
    }

    /// Plays the saved episode again in `env` (a new env of its scenario) up to where it
    /// stood, rebuilding the pending n-step returns (their transitions were stored before).
    fn restore(
        saved: &LaneState,
        env: &mut Env,
        input: &InputSpec,
        learning: &LearningConfig,
    ) -> anyhow::Result<Self> {
        let first = env.reset_from(saved.episode_rng.clone());
        let mut lane = Self::start(saved.scenario, first, input, learning);
        for action in &saved.actions {
            let step = env.step(&action.to_action(input.size))?;
            anyhow::ensure!(
                step.outcome.is_none(),
                "an episode in flight ended early when played again"
            );
            let state = Arc::new(SparseState::from_compact(
                &step.observation.compact(&input.features),
            ));
            lane.advance(*action, step, state);
        }
        anyhow::ensure!(
            lane.units == saved.units && resume::state_hash(&lane.state) == saved.state_hash,
            "an episode in flight did not arrive where it stood when played again"
        );
        lane.tally = saved.tally.clone();
        Ok(lane)
    }
}

pub struct Trainer {
    options: TrainOptions,
    input: InputSpec,
    envs: VecEnv,
    lanes: Vec<Lane>,
    memory: ReplayMemory,
    learner: Learner,
    rng: Pcg64Mcg,
    env_steps: u64,
    episodes: u64,
    updates: u64,
    /// Envs created so far (each new one gets a seed of its own).
    envs_made: u64,
    metrics: Option<csv::Writer<std::fs::File>>,
    recent_scores: std::collections::VecDeque<f32>,
    /// Held while this trainer writes its run directory.
    _lock: Option<std::fs::File>,
}

const STOPPED: &str = "training stopped, the last checkpoint is kept";

/// How many multiples of `every` lie in (before, now]: the learning batches or target
/// copies that the env steps from `before` to `now` made due.
fn crossed(before: u64, now: u64, every: u64) -> u64 {
    now / every - before / every
}

impl Trainer {
    pub fn new(options: TrainOptions) -> anyhow::Result<Self> {
        let input = Self::input(&options)?;
        let config = &options.config;
        let mut network = QNetwork::new(
            &config.network,
            input.channels,
            &options.device,
            options.seed,
        );
        if let Some(from) = &options.init_from {
            let donor = run::read_run_config(from)?;
            anyhow::ensure!(
                donor.train.network == config.network && donor.channels == input.channels,
                "{}: its network ({} channels) differs from this run's ({} channels); \
                 --init-from needs the same preset and feature layers",
                from.display(),
                donor.channels,
                input.channels
            );
            network = run::load_network(&from.join(run::MODEL_FILE), network)?;
        }
        let learner = Self::learner(&options, network, &input);
        let mut rng = Pcg64Mcg::seed_from_u64(options.seed);
        let mut envs_made = 0;
        let mut envs = Vec::with_capacity(config.envs);
        let mut lane_scenarios = Vec::with_capacity(config.envs);
        for _ in 0..config.envs {
            let pick = rng.random_range(0..options.scenarios.len());
            envs.push(Self::make_env(&options, pick, &mut envs_made));
            lane_scenarios.push(pick);
        }
        let mut envs = VecEnv::from_envs(envs, options.threads);
        let lanes = envs
            .reset()
            .into_iter()
            .zip(lane_scenarios)
            .map(|(first, scenario)| Lane::start(scenario, first, &input, &config.learning))
            .collect();
        let memory = ReplayMemory::new(config.replay.capacity, config.replay.priorities());
        let (metrics, lock) = match &options.out {
            Some(dir) => {
                let (metrics, lock) = Self::prepare_run_dir(dir, &options)?;
                (Some(metrics), Some(lock))
            }
            None => (None, None),
        };
        Ok(Self {
            input,
            envs,
            lanes,
            memory,
            learner,
            rng,
            env_steps: 0,
            episodes: 0,
            updates: 0,
            envs_made,
            metrics,
            recent_scores: Default::default(),
            _lock: lock,
            options,
        })
    }

    /// Continues the interrupted run in `options.out` from its last checkpoint, exactly as
    /// it would have gone on. `options` must give the run's recorded configuration.
    pub fn restore(options: TrainOptions) -> anyhow::Result<Self> {
        let dir = options
            .out
            .clone()
            .context("resuming needs the run directory")?;
        ensure_same_run(&dir, &options)?;
        let lock = run::lock_run_dir(&dir)?;
        let info = run::read_checkpoint(&dir)?
            .with_context(|| format!("{} has no checkpoint yet", dir.display()))?;
        anyhow::ensure!(!info.finished, "{}: the run is finished", dir.display());
        let name = info.resume.with_context(|| {
            format!(
                "{}: its checkpoint (env step {}) keeps no resume state (written before \
                 resuming existed)",
                dir.display(),
                info.env_steps
            )
        })?;
        let (folder, state) = resume::read_state(&dir, &name)?;
        anyhow::ensure!(
            options.scenario_hashes() == state.scenario_hashes,
            "{}: a training scenario ({}) changed since the run started",
            dir.display(),
            options.scenario_names.join(", ")
        );
        anyhow::ensure!(
            state.lanes.len() == options.config.envs
                && state
                    .lanes
                    .iter()
                    .all(|l| l.scenario < options.scenarios.len()),
            "{}: its trainer state does not fit the configuration",
            dir.display()
        );
        let input = Self::input(&options)?;
        let config = &options.config;
        let fresh = QNetwork::new(
            &config.network,
            input.channels,
            &options.device,
            options.seed,
        );
        let online = run::load_network(&folder.join(resume::ONLINE_FILE), fresh)?;
        let target = run::load_network(&folder.join(resume::TARGET_FILE), online.valid())?;
        let mut learner = Self::learner(&options, online, &input);
        let optimizer_path = folder.join(resume::OPTIMIZER_FILE);
        let optimizer = std::fs::read(&optimizer_path)
            .with_context(|| format!("cannot read {}", optimizer_path.display()))?;
        learner
            .restore(target, optimizer)
            .with_context(|| optimizer_path.display().to_string())?;
        let memory_path = folder.join(resume::MEMORY_FILE);
        let bytes = std::fs::read(&memory_path)
            .with_context(|| format!("cannot read {}", memory_path.display()))?;
        let memory =
            ReplayMemory::from_bytes(&bytes, config.replay.capacity, config.replay.priorities())
                .with_context(|| memory_path.display().to_string())?;
        let mut envs = Vec::with_capacity(state.lanes.len());
        let mut lanes = Vec::with_capacity(state.lanes.len());
        for saved in &state.lanes {
            // The seed is never drawn from: the episode restarts from its saved stream.
            let mut env = Env::new(
                config.network.observe(&options.scenarios[saved.scenario]),
                0,
            );
            lanes.push(
                Lane::restore(saved, &mut env, &input, &config.learning)
                    .with_context(|| dir.display().to_string())?,
            );
            envs.push(env);
        }
        let metrics = resume::reopen_metrics(&dir.join(METRICS_FILE), state.episodes)?;
        resume::prune(&dir, Some(&name))?;
        Ok(Self {
            input,
            envs: VecEnv::from_envs(envs, options.threads),
            lanes,
            memory,
            learner,
            rng: state.rng,
            env_steps: state.env_steps,
            episodes: state.episodes,
            updates: state.updates,
            envs_made: state.envs_made,
            metrics: Some(metrics),
            recent_scores: state.recent_scores.into(),
            _lock: Some(lock),
            options,
        })
    }

    /// The network's input, or why these options cannot train.
    fn input(options: &TrainOptions) -> anyhow::Result<InputSpec> {
        anyhow::ensure!(!options.scenarios.is_empty(), "no scenario to train on");
        let config = &options.config;
        config
            .validate()
            .map_err(|(field, message)| anyhow::anyhow!("configuration: {field}: {message}"))?;
        let features = options.scenarios[0].features.clone();
        for s in &options.scenarios {
            anyhow::ensure!(
                s.features == features,
                "{} and {} have different feature layers; one network cannot take both",
                options.scenarios[0].name,
                s.name
            );
        }
        Ok(InputSpec {
            channels: crate::env::channels(&features),
            features,
            size: config.network.screen_size as usize,
        })
    }

    fn learner(options: &TrainOptions, online: QNetwork, input: &InputSpec) -> Learner {
        Learner::new(
            online,
            options.config.learning.clone(),
            options.config.network.screen_heads,
            options.device.clone(),
            input.clone(),
        )
    }

    fn make_env(options: &TrainOptions, scenario: usize, made: &mut u64) -> Env {
        let scenario = options.config.network.observe(&options.scenarios[scenario]);
        *made += 1;
        Env::new(scenario, env_seed(options.seed, *made - 1))
    }

    fn prepare_run_dir(
        dir: &std::path::Path,
        options: &TrainOptions,
    ) -> anyhow::Result<(csv::Writer<std::fs::File>, std::fs::File)> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let lock = run::lock_run_dir(dir)?;
        let run = options.run_config();
        run::write_atomic(&dir.join(CONFIG_FILE), toml::to_string(&run)?.as_bytes())?;
        let path = dir.join(METRICS_FILE);
        let metrics = csv::Writer::from_path(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok((metrics, lock))
    }

    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    pub fn updates(&self) -> u64 {
        self.updates
    }

    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    pub fn memory(&self) -> &ReplayMemory {
        &self.memory
    }

    /// Mean score (win 1, draw 0.5) of the last 100 episodes.
    pub fn recent_score(&self) -> Option<f32> {
        (!self.recent_scores.is_empty())
            .then(|| self.recent_scores.iter().sum::<f32>() / self.recent_scores.len() as f32)
    }

    pub fn epsilon(&self) -> f64 {
        let config = &self.options.config;
        config.exploration.epsilon(
            self.env_steps,
            self.options.steps,
            config.learning.learning_starts,
        )
    }

    /// The acting policy: the online network chooses, the target network values.
    pub fn policy(&self) -> Policy {
        Policy::new(
            &self.learner.online,
            Some(&self.learner.target),
            self.input.clone(),
            self.learner.rule(),
        )
    }

    /// One step of every environment, then the learning batches and target copies due.
    pub fn step(&mut self) -> anyhow::Result<Vec<MetricsRow>> {
        let epsilon = self.epsilon();
        let policy = self.policy();
        let exploring = &self.options.config.exploration;
        let exploration = Exploration {
            epsilon,
            keep_greedy_pixel: exploring.keep_greedy_pixel,
            random_ties: exploring.random_ties,
        };
        let states: Vec<&SparseState> = self.lanes.iter().map(|l| &*l.state).collect();
        let available: Vec<u8> = self
            .lanes
            .iter()
            .map(|l| available_bits(&l.observation.available_actions))
            .collect();
        let decisions: Vec<Decision> = policy.act(&states, &available, exploration, &mut self.rng);
        let size = self.input.size;
        let features = &self.input.features;
        let steps = self.envs.run(|i, env| {
            let step = env.step(&decisions[i].action.to_action(size))?;
            let state = SparseState::from_compact(&step.observation.compact(features));
            Ok::<_, crate::env::ActionError>((step, Arc::new(state)))
        });
        let mut finished = Vec::new();
        for (i, result) in steps.into_iter().enumerate() {
            let (step, next_state) = result.context("the policy chose an invalid action")?;
            let decision = &decisions[i];
            let lane = &mut self.lanes[i];
            lane.tally
                .count(decision, step.reward, &lane.observation, size);
            let outcome = step.outcome;
            for transition in lane.advance(decision.action, step, next_state) {
                self.memory.push(transition);
            }
            self.env_steps += 1;
            if let Some(outcome) = outcome {
                finished.push(self.finish_episode(i, outcome, epsilon));
            }
        }
        self.learn_due()?;
        Ok(finished)
    }

    /// Records lane `i`'s episode and starts its next one (on a newly drawn scenario).
    fn finish_episode(&mut self, i: usize, outcome: Outcome, epsilon: f64) -> MetricsRow {
        self.episodes += 1;
        let tally = std::mem::take(&mut self.lanes[i].tally);
        if self.recent_scores.len() == 100 {
            self.recent_scores.pop_front();
        }
        self.recent_scores.push_back(outcome.score() as f32);
        let record = tally.record(
            EpisodeContext {
                env_step: self.env_steps,
                episode: self.episodes,
                scenario: self.options.scenarios[self.lanes[i].scenario].name.clone(),
                units: self.lanes[i].units,
                epsilon,
            },
            outcome,
        );
        let pick = if self.options.scenarios.len() > 1 {
            self.rng.random_range(0..self.options.scenarios.len())
        } else {
            0
        };
        if pick != self.lanes[i].scenario {
            self.envs.envs_mut()[i] = Self::make_env(&self.options, pick, &mut self.envs_made);
        }
        let first = self.envs.envs_mut()[i].reset();
        self.lanes[i] = Lane::start(pick, first, &self.input, &self.options.config.learning);
        record
    }

    /// The learning batches and target copies that the env steps just taken made due.
    fn learn_due(&mut self) -> anyhow::Result<()> {
        let learning = &self.options.config.learning;
        let (before, now) = (self.env_steps - self.envs.len() as u64, self.env_steps);
        if now < learning.learning_starts || self.memory.len() < learning.batch_size {
            return Ok(());
        }
        let batches = crossed(
            before.max(learning.learning_starts),
            now,
            learning.train_every,
        );
        let beta = self.options.config.replay.beta(now, self.options.steps);
        for _ in 0..batches {
            let sample = self.memory.sample(learning.batch_size, beta, &mut self.rng);
            let batch: Vec<&Transition> =
                sample.indices.iter().map(|&i| self.memory.get(i)).collect();
            let result = self.learner.learn(&batch, &sample.weights);
            anyhow::ensure!(
                result.loss.is_finite(),
                "the loss became {} at env step {} (update {}); {STOPPED}",
                result.loss,
                now,
                self.updates
            );
            self.memory.update_priorities(&sample.indices, &result.td);
            for lane in &mut self.lanes {
                lane.tally.count_update(result.loss);
            }
            self.updates += 1;
        }
        if crossed(before, now, learning.target_update) > 0 {
            self.learner.update_target();
        }
        Ok(())
    }

    pub fn write_metrics(&mut self, records: &[MetricsRow]) -> anyhow::Result<()> {
        if let Some(writer) = &mut self.metrics {
            for r in records {
                writer.serialize(r)?;
            }
            writer.flush()?;
        }
        Ok(())
    }

    /// Saves the networks and, until the run is finished, what resuming needs; unless the
    /// network's outputs are no longer finite (then the last good checkpoint stays and
    /// training stops).
    pub fn checkpoint(&self, finished: bool) -> anyhow::Result<()> {
        let Some(dir) = &self.options.out else {
            return Ok(());
        };
        let probe: Vec<&SparseState> = self.lanes.iter().map(|l| &*l.state).collect();
        let q = self.policy().q_values(&probe);
        anyhow::ensure!(
            q.iter().flatten().flatten().all(|v| v.is_finite()),
            "the network's Q values are no longer finite at env step {}; {STOPPED}",
            self.env_steps
        );
        let resume = match finished {
            true => None,
            false => Some(resume::write(dir, &self.resume_files()?)?),
        };
        save_checkpoint(
            dir,
            &self.learner.online,
            &self.learner.target,
            &CheckpointInfo {
                env_steps: self.env_steps,
                episodes: self.episodes,
                finished,
                resume: resume.clone(),
            },
        )?;
        resume::prune(dir, resume.as_deref())
    }

    fn resume_files(&self) -> anyhow::Result<ResumeFiles> {
        let lanes = self
            .lanes
            .iter()
            .zip(self.envs.envs())
            .map(|(lane, env)| lane.saved(env))
            .collect();
        Ok(ResumeFiles {
            state: TrainerState {
                format: resume::FORMAT,
                version: resume::VERSION.into(),
                scenario_hashes: self.options.scenario_hashes(),
                env_steps: self.env_steps,
                episodes: self.episodes,
                updates: self.updates,
                envs_made: self.envs_made,
                rng: self.rng.clone(),
                recent_scores: self.recent_scores.iter().copied().collect(),
                lanes,
            },
            online: run::network_bytes(&self.learner.online)?,
            target: run::network_bytes(&self.learner.target)?,
            optimizer: self.learner.optimizer_bytes()?,
            memory: self.memory.to_bytes()?,
        })
    }

    /// Trains for the configured steps, checkpointing on the way, then evaluates greedily.
    pub fn run(
        mut self,
        progress: &indicatif::ProgressBar,
    ) -> anyhow::Result<(Trainer, Vec<EvalRow>)> {
        let every = self.options.config.checkpoint_every;
        while self.env_steps < self.options.steps {
            let before = self.env_steps;
            let records = self.step()?;
            self.write_metrics(&records)?;
            if self.env_steps / every > before / every {
                self.checkpoint(false)?;
            }
            progress.set_position(self.env_steps.min(self.options.steps));
            if let Some(score) = self.recent_score() {
                progress.set_message(format!(
                    "score(100) {score:.2}  eps {:.3}  episodes {}",
                    self.epsilon(),
                    self.episodes
                ));
            }
        }
        self.checkpoint(true)?;
        progress.finish();
        let rows = self.evaluate()?;
        Ok((self, rows))
    }

    /// Greedy evaluation on every training scenario; written to the run directory.
    pub fn evaluate(&self) -> anyhow::Result<Vec<EvalRow>> {
        evaluate_run(&self.policy(), &self.options)
    }
}

/// The greedy evaluation that ends a run: on every training scenario, written to the run
/// directory (if any) as `eval.json`.
fn evaluate_run(policy: &Policy, options: &TrainOptions) -> anyhow::Result<Vec<EvalRow>> {
    let mut rows = Vec::new();
    for scenario in &options.scenarios {
        let scenario = options.config.network.observe(scenario);
        rows.push(evaluate_policy(
            policy,
            &scenario,
            "trained",
            options.config.eval_episodes,
            options.seed.wrapping_add(1),
            0.0,
            options.threads,
        )?);
    }
    if let Some(dir) = &options.out {
        run::write_atomic(
            &dir.join(EVAL_FILE),
            serde_json::to_string_pretty(&rows)?.as_bytes(),
        )?;
    }
    Ok(rows)
}

/// Refuses, naming the fields that differ, options other than those `dir`'s run recorded.
fn ensure_same_run(dir: &std::path::Path, options: &TrainOptions) -> anyhow::Result<()> {
    let differ = resume::differences(&run::read_run_config(dir)?, &options.run_config());
    anyhow::ensure!(
        differ.is_empty(),
        "{} holds a run of another configuration: {}",
        dir.display(),
        differ.join("; ")
    );
    Ok(())
}

/// What resuming a run directory found and did.
pub enum Resumed {
    /// The run had finished and been evaluated before: nothing was done.
    AlreadyFinished(CheckpointInfo),
    /// The run went on to its end (its trainer), or only its final evaluation was missing
    /// and ran (no trainer); then the evaluation's rows.
    Completed(Option<Trainer>, Vec<EvalRow>),
}

/// Brings the run in `options.out` to its end: from its last checkpoint; from the start
/// if it stopped before its first (nothing was saved to continue from); or, finished but
/// not evaluated, its evaluation only. `options` must give the run's recorded
/// configuration: another one is refused, naming what differs.
pub fn resume(options: TrainOptions, progress: &indicatif::ProgressBar) -> anyhow::Result<Resumed> {
    let dir = options
        .out
        .clone()
        .context("resuming needs the run directory")?;
    ensure_same_run(&dir, &options)?;
    match run::read_checkpoint(&dir)? {
        Some(info) if info.finished && dir.join(EVAL_FILE).exists() => {
            Ok(Resumed::AlreadyFinished(info))
        }
        Some(info) if info.finished => {
            let model = Model::load(&dir, &options.device.clone().inner())?;
            let policy = model.policy(&options.scenarios[0]);
            Ok(Resumed::Completed(None, evaluate_run(&policy, &options)?))
        }
        Some(_) => {
            let (trainer, rows) = Trainer::restore(options)?.run(progress)?;
            Ok(Resumed::Completed(Some(trainer), rows))
        }
        None => {
            let (trainer, rows) = Trainer::new(options)?.run(progress)?;
            Ok(Resumed::Completed(Some(trainer), rows))
        }
    }
}

/// A policy's score table row on `scenario` (already at the policy's screen size): the
/// same evaluation as the scripted players get.
pub fn evaluate_policy(
    policy: &Policy,
    scenario: &Scenario,
    name: &str,
    episodes: u32,
    seed: u64,
    epsilon: f64,
    threads: usize,
) -> anyhow::Result<EvalRow> {
    let make = DqnPlayer::factory(name.to_string(), policy.clone(), epsilon);
    let progress = indicatif::ProgressBar::hidden();
    Ok(eval::evaluate(
        scenario, name, &make, episodes, seed, threads, &progress,
    )?)
}
