//! `bench checkpoint`: what a resumable checkpoint costs, by part.

use std::fmt;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::agent::TrainConfig;
use crate::scenario::Scenario;

/// What a resumable checkpoint costs at a preset: its folder's size by part, and the time
/// to write it and read it back.
#[derive(Debug, Clone, Serialize)]
pub struct CheckpointReport {
    pub preset: String,
    pub scenario: String,
    pub transitions: usize,
    pub memory_bytes: usize,
    /// Online and target networks together.
    pub network_bytes: usize,
    pub optimizer_bytes: usize,
    pub write_s: f64,
    pub read_s: f64,
}

impl fmt::Display for CheckpointReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mb = |b: usize| b as f64 / 1e6;
        write!(
            f,
            "{} on {}: resume folder {:.1} MB (replay memory {:.1} MB for {} transitions, \
             networks {:.2} MB, optimizer {:.2} MB), written in {:.2} s, memory read back in {:.2} s",
            self.preset,
            self.scenario,
            mb(self.memory_bytes + self.network_bytes + self.optimizer_bytes),
            mb(self.memory_bytes),
            self.transitions,
            mb(self.network_bytes),
            mb(self.optimizer_bytes),
            self.write_s,
            self.read_s
        )
    }
}

/// Fills a replay memory of the preset's capacity with random play on `scenario`, takes
/// one learning step (so that Adam has its moments), then writes the resume folder a
/// checkpoint writes into a temporary run directory and reads the memory back.
pub fn bench_checkpoint(
    scenario: &Scenario,
    preset: &str,
    config: TrainConfig,
    device: burn::tensor::Device,
) -> anyhow::Result<CheckpointReport> {
    use crate::agent::action::available_bits;
    use crate::agent::batch::InputSpec;
    use crate::agent::learner::Learner;
    use crate::agent::network::QNetwork;
    use crate::agent::policy::random_action;
    use crate::agent::replay::{NStepBuffer, ReplayMemory, Transition};
    use crate::agent::{resume, run};
    use crate::env::{Env, SparseState};
    use rand::SeedableRng;

    let scenario = config.network.observe(scenario);
    let size = scenario.screen_size as usize;
    let input = InputSpec::new(scenario.features.clone(), &config.network);
    let capacity = config.replay.capacity;
    let mut memory = ReplayMemory::new(capacity, config.replay.priorities());
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
    let mut env = Env::new(scenario.clone(), 0);
    let sparse = |o: &crate::env::Observation| {
        Arc::new(SparseState::from_compact(&o.compact(&input.features)))
    };
    let mut observation = env.reset().observation;
    let mut state = sparse(&observation);
    let mut pending = NStepBuffer::new(1, config.learning.discount);
    while memory.len() < capacity {
        let action = random_action(
            available_bits(&observation.available_actions),
            size,
            &mut rng,
        );
        let step = env.step(&action.to_action(size))?;
        let next = sparse(&step.observation);
        let last = step.last();
        for t in pending.push(
            state,
            action,
            step.reward,
            &next,
            available_bits(&step.observation.available_actions),
            last,
        ) {
            memory.push(t);
        }
        (observation, state) = match last {
            true => {
                let first = env.reset().observation;
                let s = sparse(&first);
                (first, s)
            }
            false => (step.observation, next),
        };
    }
    let network = QNetwork::new(
        &config.network,
        input.channels,
        &device.clone().autodiff(),
        0,
    );
    let mut learner = Learner::new(
        network,
        config.learning.clone(),
        config.network.screen_heads,
        device.autodiff(),
        input,
    );
    let batch: Vec<&Transition> = (0..config.learning.batch_size)
        .map(|i| memory.get(i))
        .collect();
    let batch = learner.batch(&batch, &vec![1.0; batch.len()]);
    learner.learn(batch, &mut Default::default());

    let dir =
        std::env::temp_dir().join(format!("skirmish-bench-checkpoint-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let start = Instant::now();
    let files = resume::ResumeFiles {
        state: resume::TrainerState {
            format: resume::FORMAT,
            version: resume::VERSION.into(),
            scenario_hashes: vec![crate::recording::scenario_hash(&scenario)],
            env_steps: capacity as u64,
            episodes: 0,
            updates: 1,
            envs_made: 1,
            rng: rng.clone(),
            recent_scores: Vec::new(),
            validations: Vec::new(),
            lanes: Vec::new(),
        },
        online: run::network_bytes(&learner.online)?,
        target: run::network_bytes(&learner.target)?,
        optimizer: learner.optimizer_bytes()?,
        memory: memory.to_bytes()?,
        averaged: None,
        best: None,
    };
    let name = resume::write(&dir, &files)?;
    let write_s = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let bytes = std::fs::read(dir.join(&name).join(resume::MEMORY_FILE))?;
    let read = ReplayMemory::from_bytes(&bytes, capacity, config.replay.priorities())?;
    let read_s = start.elapsed().as_secs_f64();
    anyhow::ensure!(read.len() == memory.len(), "the memory read back differs");
    std::fs::remove_dir_all(&dir)?;
    Ok(CheckpointReport {
        preset: preset.to_string(),
        scenario: scenario.name.clone(),
        transitions: memory.len(),
        memory_bytes: files.memory.len(),
        network_bytes: files.online.len() + files.target.len(),
        optimizer_bytes: files.optimizer.len(),
        write_s,
        read_s,
    })
}
