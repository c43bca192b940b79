//! The training loop: acting in a `VecEnv`, storing transitions, learning batches,
//! target copies, metrics, checkpoints and a final evaluation.
//!
//! The algorithm, with the function that does each step:
//!
//! ```text
//! Q <- a fresh network; Q_target <- a copy of Q                 fresh_network, Learner::new
//! for each round of the environments, until `steps` env steps:  Trainer::step
//!     epsilon <- schedule(step) (1 during the random warm-up)  ExplorationConfig::epsilon
//!     per env: a <- greedy a by the rule (Q chooses,           Policy::act, GreedyRule::choose
//!              Q_target values), or random with prob. epsilon   Trainer::step
//!              (the guide's action instead with prob. share)
//!     step every env; store (s, a, R, s', available(s'), done)  Lane::advance (NStepBuffer),
//!         with R the n-step return                              ReplayMemory::push
//!     for each multiple of `train_every` passed:                learn_due, crossed
//!         batch, weights <- prioritized sample (beta annealed)  ReplayMemory::sample
//!         a' <- greedy in s' by the same rule                   Learner::learn
//!         y  <- R + gamma^n (1 - done) mean_d m'_d Q_target_d(s', a'_d)
//!         loss <- sum_d mean over users of w m_d Huber(y - Q_d(s, a_d))  component_loss
//!         Adam step on loss; priorities <- mean_d |y - Q_d|     ReplayMemory::update_priorities
//!         Q_avg <- decay Q_avg + (1 - decay) Q (if ema_decay > 0) QNetwork::averaged_toward
//!     at each multiple of `target_update` passed: Q_target <- Q  Learner::update_target
//!     at each multiple of `validation.every`, and at the end:    Trainer::validate
//!         score the greedy policy of Q_avg (else Q); keep it and
//!         Q_target if the best
//!     at each multiple of `checkpoint_every`: the networks, and  Trainer::checkpoint,
//!         all that resuming needs                               resume::write
//! deliver the best-validated networks (else Q_avg or Q); evaluate  Trainer::evaluate
//! ```
//!
//! Beside this file: `options` (what a run is given: `TrainOptions::fresh_network`),
//! `lane` (an environment's episode in flight), `checkpoint` (saving, restoring and
//! resuming a trainer) and `evaluation`.

use std::collections::VecDeque;
use std::sync::Arc;

use anyhow::Context;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::action::{ComponentAction, available_bits};
use super::batch::InputSpec;
use super::evaluation::{Validation, evaluate_run, is_better, validate_policy};
use super::lane::Lane;
use super::learner::Learner;
use super::metrics::{EpisodeContext, MetricsRow};
use super::network::QNetwork;
use super::options::TrainOptions;
use super::policy::{Decision, Exploration, Policy};
use super::replay::{ReplayMemory, Transition};
use super::run;
use super::timing::StepTimes;
use crate::env::{SparseState, VecEnv};
use crate::eval::EvalRow;
use crate::progress::Progress;
use crate::sim::Outcome;

/// One training run: its envs stepped in lockstep by the epsilon-greedy policy, the replay
/// memory, the learner, the metrics, validations and checkpoints of its run directory.
/// Made by [`Trainer::new`] or from a checkpoint ([`super::checkpoint::resume`]);
/// [`Trainer::run`] trains to the end and evaluates greedily.
pub struct Trainer {
    pub(super) options: TrainOptions,
    pub(super) input: InputSpec,
    pub(super) envs: VecEnv,
    pub(super) lanes: Vec<Lane>,
    pub(super) memory: ReplayMemory,
    pub(super) learner: Learner,
    pub(super) rng: Pcg64Mcg,
    pub(super) env_steps: u64,
    pub(super) episodes: u64,
    pub(super) updates: u64,
    /// Envs created so far (each new one gets a seed of its own).
    pub(super) envs_made: u64,
    pub(super) metrics: Option<csv::Writer<std::fs::File>>,
    pub(super) recent_scores: VecDeque<f32>,
    /// Every validation so far, in order.
    pub(super) validations: Vec<Validation>,
    /// The best validation's networks: what the run delivers.
    pub(super) best: Option<BestNetworks>,
    /// Held while this trainer writes its run directory.
    pub(super) _lock: Option<std::fs::File>,
    /// Wall time so far by part of the step.
    pub(super) times: StepTimes,
}

/// The networks at the best validation so far.
pub(super) struct BestNetworks {
    pub env_step: u64,
    pub score: f64,
    /// The policy network: the online one, or its moving average.
    pub online: QNetwork,
    pub target: QNetwork,
}

pub(super) const STOPPED: &str = "training stopped, the last checkpoint is kept";

/// How many multiples of `every` lie in (before, now]: the learning batches, target
/// copies or checkpoints that the env steps from `before` to `now` made due.
fn crossed(before: u64, now: u64, every: u64) -> u64 {
    now / every - before / every
}

impl Trainer {
    pub fn new(options: TrainOptions) -> anyhow::Result<Self> {
        let input = options.input()?;
        let config = &options.config;
        let mut network = options.fresh_network(&input);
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
        let learner = options.learner(network, &input);
        let mut rng = Pcg64Mcg::seed_from_u64(options.seed);
        let mut envs_made = 0;
        let mut envs = Vec::with_capacity(config.envs);
        let mut lane_scenarios = Vec::with_capacity(config.envs);
        for _ in 0..config.envs {
            let pick = rng.random_range(0..options.scenarios.len());
            envs.push(options.make_env(pick, &mut envs_made));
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
                let (metrics, lock) = run::start_run_dir(dir, &options.run_config())?;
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
            times: Default::default(),
            validations: Vec::new(),
            best: None,
            _lock: lock,
            options,
        })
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

    /// Wall time so far by part of the step (since this trainer was made or resumed).
    pub fn times(&self) -> &StepTimes {
        &self.times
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
        self.policy_of(&self.learner.online, &self.learner.target)
    }

    /// The policy the run validates: the policy network (the online network's moving
    /// average, else the online network) chooses, the target network values.
    fn validated_policy(&self) -> Policy {
        self.policy_of(self.learner.policy_network(), &self.learner.target)
    }

    /// The policy the run delivers: the best validation's networks, else the policy
    /// network now.
    pub fn delivered_policy(&self) -> Policy {
        match &self.best {
            Some(best) => self.policy_of(&best.online, &best.target),
            None => self.validated_policy(),
        }
    }

    fn policy_of(&self, chooser: &QNetwork, evaluator: &QNetwork) -> Policy {
        Policy::new(
            chooser,
            Some(evaluator),
            self.input.clone(),
            self.learner.rule(),
        )
    }

    /// Every validation so far, in order.
    pub fn validations(&self) -> &[Validation] {
        &self.validations
    }

    /// One step of every environment, then the learning batches and target copies due.
    pub fn step(&mut self) -> anyhow::Result<Vec<MetricsRow>> {
        let epsilon = self.epsilon();
        let policy = self.policy();
        let configured = &self.options.config.exploration;
        let exploration = Exploration {
            epsilon,
            keep_greedy_pixel: configured.keep_greedy_pixel,
            random_ties: configured.random_ties,
        };
        let states: Vec<&SparseState> = self.lanes.iter().map(|l| &*l.state).collect();
        let available: Vec<u8> = self
            .lanes
            .iter()
            .map(|l| available_bits(&l.observation.available_actions))
            .collect();
        let rng = &mut self.rng;
        let mut decisions: Vec<Decision> = StepTimes::time(&mut self.times.acting, || {
            policy.act(&states, &available, exploration, rng)
        });
        if configured.guide_share > 0.0 {
            for (decision, lane) in decisions.iter_mut().zip(&self.lanes) {
                if decision.explored && self.rng.random_bool(configured.guide_share) {
                    // Seeded from the trainer's generator, so a resumed run guides alike.
                    let mut player = configured.guide.player(self.rng.random());
                    let action = player.act(&lane.observation);
                    decision.action = ComponentAction::from_action(&action, self.input.size);
                }
            }
        }
        let input = &self.input;
        let envs = &mut self.envs;
        let steps = StepTimes::time(&mut self.times.env, || {
            envs.run(|i, env| {
                let step = env.step(&decisions[i].action.to_action(input.size))?;
                let state = Arc::new(input.state(&step.observation));
                Ok::<_, crate::env::ActionError>((step, state))
            })
        });
        let size = self.input.size;
        let mut finished = Vec::new();
        for (i, result) in steps.into_iter().enumerate() {
            let (step, next_state) = result.context("the policy chose an invalid action")?;
            let decision = &decisions[i];
            let lane = &mut self.lanes[i];
            lane.tally
                .count(decision, step.reward, &lane.observation, size);
            let outcome = step.outcome;
            let memory = &mut self.memory;
            StepTimes::time(&mut self.times.replay, || {
                for transition in lane.advance(decision.action, step, next_state) {
                    memory.push(transition);
                }
            });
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
            self.envs.envs_mut()[i] = self.options.make_env(pick, &mut self.envs_made);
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
            let (memory, rng) = (&self.memory, &mut self.rng);
            let sample = StepTimes::time(&mut self.times.replay, || {
                memory.sample(learning.batch_size, beta, rng)
            });
            let learner = &mut self.learner;
            let batch = StepTimes::time(&mut self.times.inputs, || {
                let transitions: Vec<&Transition> =
                    sample.indices.iter().map(|&i| memory.get(i)).collect();
                learner.batch(&transitions, &sample.weights)
            });
            let result = learner.learn(batch, &mut self.times);
            anyhow::ensure!(
                result.loss.is_finite(),
                "the loss became {} at env step {} (update {}); {STOPPED}",
                result.loss,
                now,
                self.updates
            );
            let memory = &mut self.memory;
            StepTimes::time(&mut self.times.replay, || {
                memory.update_priorities(&sample.indices, &result.td)
            });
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

    /// Trains for the configured steps, checkpointing on the way, then evaluates greedily.
    pub fn run(mut self, progress: &dyn Progress) -> anyhow::Result<(Trainer, Vec<EvalRow>)> {
        let every = self.options.config.checkpoint_every;
        let validation = self.options.config.validation.clone();
        while self.env_steps < self.options.steps {
            let before = self.env_steps;
            let records = self.step()?;
            self.write_metrics(&records)?;
            let ending = self.env_steps >= self.options.steps;
            if validation.enabled()
                && (ending || crossed(before, self.env_steps, validation.every) > 0)
            {
                self.validate()?;
            }
            if crossed(before, self.env_steps, every) > 0 {
                self.checkpoint(false)?;
            }
            progress.set_position(self.env_steps.min(self.options.steps));
            if let Some(score) = self.recent_score() {
                let best = match &self.best {
                    Some(b) => format!("  best validation {:.3} at {}", b.score, b.env_step),
                    None => String::new(),
                };
                progress.set_message(format!(
                    "score(100) {score:.2}  eps {:.3}  episodes {}{best}",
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

    /// Validates the greedy policy now; its networks become the best if they beat every
    /// earlier validation. All validations are written to the run directory.
    fn validate(&mut self) -> anyhow::Result<()> {
        let validation = validate_policy(&self.validated_policy(), &self.options, self.env_steps)?;
        if is_better(validation.score, self.best.as_ref().map(|b| b.score)) {
            self.best = Some(BestNetworks {
                env_step: validation.env_step,
                score: validation.score,
                online: self.learner.policy_network().snapshot(),
                target: self.learner.target.snapshot(),
            });
        }
        self.validations.push(validation);
        if let Some(dir) = &self.options.out {
            run::write_atomic(
                &dir.join(run::VALIDATION_FILE),
                serde_json::to_string_pretty(&self.validations)?.as_bytes(),
            )?;
        }
        Ok(())
    }

    /// Greedy evaluation of the delivered policy on every training scenario; written to
    /// the run directory.
    pub fn evaluate(&self) -> anyhow::Result<Vec<EvalRow>> {
        evaluate_run(&self.delivered_policy(), &self.options)
    }
}

#[cfg(test)]
mod tests {
    use super::crossed;

    #[test]
    fn crossed_counts_the_multiples_passed_whatever_the_stride() {
        // Stepping 8 envs at a time past a cadence of 10: due at 10, 20, 30, 40.
        let due: Vec<u64> = (0..5).map(|k| crossed(8 * k, 8 * (k + 1), 10)).collect();
        assert_eq!(due, [0, 1, 1, 1, 1]);
        // A stride longer than the cadence makes several due at once; a stride ending on a
        // multiple counts it, one starting on it does not.
        assert_eq!(crossed(0, 35, 10), 3);
        assert_eq!(crossed(10, 20, 10), 1);
        assert_eq!(crossed(20, 21, 10), 0);
        assert_eq!(crossed(7, 7, 10), 0);
    }
}
