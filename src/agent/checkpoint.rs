//! A trainer's checkpoints and going on from them: what [`Trainer::checkpoint`] saves,
//! [`Trainer::restore`] reads back, and [`resume`], which brings an interrupted run to
//! its end. The files' layout is [`super::resume`]'s.

use std::path::PathBuf;

use anyhow::Context;
use burn::module::Module;

use super::evaluation::{Validation, evaluate_run, first_best};
use super::lane::Lane;
use super::options::TrainOptions;
use super::replay::ReplayMemory;
use super::resume::{self, BestFiles, ResumeFiles, TrainerState};
use super::run::{
    self, CheckpointInfo, EVAL_FILE, LAST_MODEL_FILE, LAST_TARGET_FILE, METRICS_FILE, Model,
    save_checkpoint,
};
use super::train::{BestNetworks, STOPPED, Trainer};
use crate::env::{Env, SparseState, VecEnv};
use crate::eval::EvalRow;
use crate::progress::Progress;

impl Trainer {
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
        // A finished validated run delivers its best-validated networks, the last beside.
        let (online, target, model_env_step) = match (&self.best, finished) {
            (Some(best), true) => {
                run::write_atomic(
                    &dir.join(LAST_MODEL_FILE),
                    &run::network_bytes(self.learner.policy_network())?,
                )?;
                run::write_atomic(
                    &dir.join(LAST_TARGET_FILE),
                    &run::network_bytes(&self.learner.target)?,
                )?;
                (&best.online, &best.target, Some(best.env_step))
            }
            _ => (self.learner.policy_network(), &self.learner.target, None),
        };
        save_checkpoint(
            dir,
            online,
            target,
            &CheckpointInfo {
                env_steps: self.env_steps,
                episodes: self.episodes,
                finished,
                resume: resume.clone(),
                model_env_step,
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
                validations: self.validations.clone(),
                lanes,
            },
            best: match &self.best {
                Some(best) => Some(BestFiles {
                    online: run::network_bytes(&best.online)?,
                    target: run::network_bytes(&best.target)?,
                }),
                None => None,
            },
            online: run::network_bytes(&self.learner.online)?,
            target: run::network_bytes(&self.learner.target)?,
            optimizer: self.learner.optimizer_bytes()?,
            memory: self.memory.to_bytes()?,
            averaged: match &self.learner.averaged {
                Some(averaged) => Some(run::network_bytes(averaged)?),
                None => None,
            },
        })
    }

    /// Continues the interrupted run in `options.out` from its last checkpoint, exactly as
    /// it would have gone on. `options` must give the run's recorded configuration.
    pub fn restore(options: TrainOptions) -> anyhow::Result<Self> {
        let dir = recorded_run_dir(&options)?;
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
        let input = options.input()?;
        let config = &options.config;
        let online = run::load_network(
            &folder.join(resume::ONLINE_FILE),
            options.fresh_network(&input),
        )?;
        let target = run::load_network(&folder.join(resume::TARGET_FILE), online.valid())?;
        let averaged = match config.learning.ema_decay > 0.0 {
            true => Some(run::load_network(
                &folder.join(resume::AVERAGED_FILE),
                online.valid(),
            )?),
            false => None,
        };
        let mut learner = options.learner(online, &input);
        let optimizer_path = folder.join(resume::OPTIMIZER_FILE);
        learner
            .restore(target, run::read(&optimizer_path)?, averaged)
            .with_context(|| optimizer_path.display().to_string())?;
        let memory_path = folder.join(resume::MEMORY_FILE);
        let (capacity, priorities) = (config.replay.capacity, config.replay.priorities());
        let memory = ReplayMemory::from_bytes(&run::read(&memory_path)?, capacity, priorities)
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
        let best = match best_validation(&state.validations) {
            Some(validation) => Some(BestNetworks {
                env_step: validation.env_step,
                score: validation.score,
                online: run::load_network(
                    &folder.join(resume::BEST_ONLINE_FILE),
                    options.fresh_network(&input),
                )?,
                target: run::load_network(
                    &folder.join(resume::BEST_TARGET_FILE),
                    options.fresh_network(&input),
                )?,
            }),
            None => None,
        };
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
            times: Default::default(),
            validations: state.validations,
            best,
            _lock: Some(lock),
            options,
        })
    }
}

/// The validation whose networks are the best, as [`Trainer`] keeps them.
fn best_validation(validations: &[Validation]) -> Option<&Validation> {
    first_best(validations.iter().map(|v| v.score)).map(|i| &validations[i])
}

/// The run directory of `options`, refused (naming the fields that differ) unless it
/// recorded these options: a run goes on only as it started.
fn recorded_run_dir(options: &TrainOptions) -> anyhow::Result<PathBuf> {
    let dir = options
        .out
        .clone()
        .context("resuming needs the run directory")?;
    let differ = resume::differences(&run::read_run_config(&dir)?, &options.run_config());
    anyhow::ensure!(
        differ.is_empty(),
        "{} holds a run of another configuration: {}",
        dir.display(),
        differ.join("; ")
    );
    Ok(dir)
}

/// What resuming a run directory found and did.
pub enum Resumed {
    /// The run had finished and been evaluated before: nothing was done.
    AlreadyFinished(CheckpointInfo),
    /// The run went on to its end (its trainer), or only its final evaluation was missing
    /// and ran (no trainer); then the evaluation's rows.
    Completed(Option<Box<Trainer>>, Vec<EvalRow>),
}

/// Brings the run in `options.out` to its end: from its last checkpoint; from the start
/// if it stopped before its first (nothing was saved to continue from); or, finished but
/// not evaluated, its evaluation only. `options` must give the run's recorded
/// configuration: another one is refused, naming what differs.
pub fn resume(options: TrainOptions, progress: &dyn Progress) -> anyhow::Result<Resumed> {
    let dir = recorded_run_dir(&options)?;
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
            Ok(Resumed::Completed(Some(Box::new(trainer)), rows))
        }
        None => {
            let (trainer, rows) = Trainer::new(options)?.run(progress)?;
            Ok(Resumed::Completed(Some(Box::new(trainer)), rows))
        }
    }
}
