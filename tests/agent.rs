//! The learning agent's behaviour through its public API: learning steps, target copies
//! and checkpoints, devices that agree, bandits learned or not, training runs. Unit tests
//! of its parts (replay, losses, greedy rule, network, n-step returns, config overrides)
//! are next to the code in `src/agent`.

mod common;

use common::{close, tiny_input};

use std::sync::Arc;

use burn::tensor::Device;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use skirmish::agent::action::ComponentAction;
use skirmish::agent::batch::InputSpec;
use skirmish::agent::config::{ScreenHeads, Selection, TrainConfig, ValidationConfig};
use skirmish::agent::greedy::GreedyRule;
use skirmish::agent::learner::Learner;
use skirmish::agent::network::QNetwork;
use skirmish::agent::policy::Policy;
use skirmish::agent::replay::Transition;
use skirmish::agent::run::{self, Model, RunConfig};
use skirmish::agent::{TrainOptions, Trainer, Validation, evaluate_policy, validate_policy};
use skirmish::env::{Env, SparseState};
use skirmish::eval::{self, EvalSpec};
use skirmish::players::Scripted;
use skirmish::progress::Unwatched;

/// burn's Flex backend spreads work over the process-wide rayon pool, and how a parallel
/// float reduction splits depends on what else runs there; the tests of this binary
/// take turns so that a seeded run repeats bit for bit, as it does in its own process.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// An evaluation of `episodes` from `seed` on 2 threads.
fn spec(episodes: u32, seed: u64) -> EvalSpec {
    EvalSpec {
        episodes,
        seed,
        threads: 2,
    }
}

/// The reference's greedy rule (function head, one shared screen head), one network.
fn reference_policy(network: &QNetwork, input: &InputSpec) -> Policy {
    let rule = GreedyRule::new(Selection::FunctionHead, ScreenHeads::Shared, input.size);
    Policy::new(network, None, input.clone(), rule)
}

#[test]
fn target_copy_and_checkpoint_round_trip_keep_q_values() {
    let _turn = serial();
    let scenario = common::scenario("4m");
    let input = tiny_input(&scenario);
    let config = TrainConfig::tiny();
    let device = Device::flex().autodiff();
    let network = QNetwork::new(&config.network, input.channels, &device, 7);
    let mut learner = Learner::new(
        network,
        config.learning.clone(),
        config.network.screen_heads,
        device.clone(),
        input.clone(),
    );
    let states: Vec<Arc<SparseState>> = common::observed_states("4m", &input, 9)
        .into_iter()
        .map(Arc::new)
        .collect();
    let batch: Vec<Transition> = states
        .windows(2)
        .map(|w| Transition {
            state: w[0].clone(),
            action: ComponentAction {
                function: 3,
                screen: 10,
                screen2: 0,
            },
            reward: 1.0,
            next_state: w[1].clone(),
            next_available: 0b11111,
            terminal: false,
        })
        .collect();
    let refs: Vec<&Transition> = batch.iter().collect();
    let probe: Vec<&SparseState> = states.iter().map(|s| &**s).collect();
    let q_of = |net: &QNetwork| reference_policy(net, &input).q_values(&probe);
    let before = q_of(&learner.online);
    let (kept, shared) = (learner.online.snapshot(), learner.online.clone());
    for _ in 0..3 {
        let batch = learner.batch(&refs, &vec![1.0; refs.len()]);
        let result = learner.learn(batch, &mut Default::default());
        assert!(result.loss.is_finite());
        assert_eq!(result.td.len(), refs.len());
    }
    let after = q_of(&learner.online);
    assert_ne!(before, after, "three Adam steps change the Q values");
    assert_eq!(q_of(&kept), before, "a snapshot stays as it was");
    assert_ne!(
        q_of(&shared),
        before,
        "a clone shares BatchNorm's running statistics, which training moved"
    );
    assert_eq!(
        q_of(&learner.target),
        before,
        "the target is the copy made at the start"
    );
    learner.update_target();
    assert_eq!(q_of(&learner.target), after);

    let dir = common::fresh_dir("checkpoint");
    run::save_checkpoint(
        &dir,
        &learner.online,
        &learner.target,
        &run::CheckpointInfo {
            env_steps: 1,
            episodes: 0,
            finished: true,
            resume: None,
            model_env_step: None,
        },
    )
    .unwrap();
    let fresh = QNetwork::new(&config.network, input.channels, &Device::flex(), 0);
    let loaded = run::load_network(&dir.join(run::MODEL_FILE), fresh).unwrap();
    assert_eq!(
        q_of(&loaded),
        after,
        "save -> load gives identical Q values"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary files are left behind");
    std::fs::write(dir.join(run::MODEL_FILE), b"not a model").unwrap();
    let fresh = QNetwork::new(&config.network, input.channels, &Device::flex(), 0);
    let error = run::load_network(&dir.join(run::MODEL_FILE), fresh).unwrap_err();
    assert!(error.to_string().contains("not a model file"), "{error}");
}

#[test]
fn sparse_state_round_trips_and_gives_the_same_tensor() {
    let _turn = serial();
    let scenario = common::scenario("8s");
    let mut env = Env::new(scenario.clone(), 2);
    let first = env.reset();
    let compact = first.observation.compact(&scenario.features);
    let sparse = SparseState::from_compact(&compact);
    assert_eq!(sparse.to_compact(), compact);
    assert!(!sparse.cells.is_empty());
    let slot = skirmish::env::channels(&scenario.features) * compact.size * compact.size;
    let mut from_sparse = vec![0.0; slot];
    sparse.write_tensor(&scenario.features, 1, &mut from_sparse);
    assert_eq!(from_sparse, compact.to_tensor(&scenario.features));
    assert!(
        sparse.bytes() * 10 < compact.codes.len(),
        "sparse {} bytes vs compact {}",
        sparse.bytes(),
        compact.codes.len()
    );
}

#[test]
fn wgpu_and_cpu_agree_on_a_tiny_network() {
    let _turn = serial();
    let (gpu, line) = match skirmish::agent::device::select(skirmish::agent::DeviceChoice::Wgpu) {
        Ok(found) => found,
        Err(e) => {
            common::skip_without_vulkan("wgpu_and_cpu_agree_on_a_tiny_network", &e.to_string());
            return;
        }
    };
    eprintln!("{line}");
    let scenario = common::scenario("4m");
    // The tiny network, and the same with cpu84's patchifying first block.
    let mut patchified = TrainConfig::tiny().network;
    patchified.trunk[0] = skirmish::agent::config::ConvBlock::new(2, &[2]).strided(2);
    for config in [TrainConfig::tiny().network, patchified] {
        let input = InputSpec::new(scenario.features.clone(), &config);
        let cpu = Device::flex();
        let network = QNetwork::new(&config, input.channels, &cpu, 0);
        let on_gpu = burn::module::Module::to_device(network.clone(), &gpu);
        let states = common::observed_states("4m", &input, 4);
        let probe: Vec<&SparseState> = states.iter().collect();
        let a = reference_policy(&network, &input).q_values(&probe);
        let b = reference_policy(&on_gpu, &input).q_values(&probe);
        for (ra, rb) in a.iter().zip(&b) {
            for (ca, cb) in ra.iter().zip(rb) {
                for (x, y) in ca.iter().zip(cb) {
                    assert!(close(*x, *y, 1e-3), "cpu {x} vs wgpu {y}");
                }
            }
        }
    }
}

/// One-step episodes on real observations: select_army pays 1, attack_screen pays 2 at
/// one pixel and 0.2 elsewhere, the rest 0, on off-policy data in which attacks and the
/// paying pixel are over-represented; then `learner`'s greedy action in two states.
fn contextual_bandit(config: &TrainConfig) -> Vec<ComponentAction> {
    let scenario = common::scenario("4m");
    let input = tiny_input(&scenario);
    let device = Device::flex().autodiff();
    let network = QNetwork::new(&config.network, input.channels, &device, 3);
    let mut learner = Learner::new(
        network,
        config.learning.clone(),
        config.network.screen_heads,
        device,
        input.clone(),
    );
    let states: Vec<Arc<SparseState>> = common::observed_states("4m", &input, 20)
        .into_iter()
        .map(Arc::new)
        .collect();
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    let pixels = (input.size * input.size) as u32;
    for _ in 0..400 {
        let batch: Vec<Transition> = (0..32)
            .map(|_| {
                use rand::RngExt;
                let state = states[rng.random_range(0..states.len())].clone();
                let function = if rng.random_bool(0.5) {
                    3
                } else {
                    rng.random_range(0..5u8)
                };
                let screen = if rng.random_bool(0.25) {
                    BANDIT_GOAL
                } else {
                    rng.random_range(0..pixels)
                };
                let reward = match function {
                    2 => 1.0,
                    3 if screen == BANDIT_GOAL => 2.0,
                    3 => 0.2,
                    _ => 0.0,
                };
                Transition {
                    next_state: state.clone(),
                    state,
                    action: ComponentAction {
                        function,
                        screen,
                        // Every pixel of the second corner's head is seen, as exploration
                        // would: left untrained, its arbitrary maximum could pass for value.
                        screen2: rng.random_range(0..pixels),
                    },
                    reward,
                    next_available: 0b11111,
                    terminal: true,
                }
            })
            .collect();
        let refs: Vec<&Transition> = batch.iter().collect();
        let batch = learner.batch(&refs, &vec![1.0; refs.len()]);
        let loss = learner.learn(batch, &mut Default::default()).loss;
        assert!(loss.is_finite());
    }
    learner.update_target();
    let policy = Policy::new(
        &learner.online,
        Some(&learner.target),
        input,
        learner.rule(),
    );
    policy
        .greedy(&[&*states[0], &*states[7]], &[0b11111, 0b11111])
        .into_iter()
        .map(|(greedy, _)| greedy.action)
        .collect()
}

const BANDIT_GOAL: u32 = 10;

#[test]
fn the_learner_finds_that_attacking_the_paying_pixel_beats_selecting() {
    let _turn = serial();
    // Attack at the goal (2.0) beats select_army (1.0) once each function is scored by
    // its own components and the attack pixel has a head of its own.
    let config = TrainConfig::tiny().with_all_learner_options();
    assert_eq!(config.learning.selection, Selection::Joint);
    assert_eq!(config.network.screen_heads, ScreenHeads::PerFunction);
    for action in contextual_bandit(&config) {
        assert_eq!(action.function, 3, "attack_screen: {action:?}");
        assert_eq!(action.screen, BANDIT_GOAL, "the paying pixel");
    }
}

#[test]
fn the_reference_rule_prefers_selecting_in_the_bandit_the_no_op_fixed_point() {
    let _turn = serial();
    // The function head alone values attack_screen at the data's pixels (mostly not the
    // goal: 0.25 * 2 + 0.75 * 0.2 = 0.65 < 1): the reference's greedy policy never
    // attacks where it pays. This is the failure the options above exist for.
    for action in contextual_bandit(&TrainConfig::tiny()) {
        assert_eq!(action.function, 2, "select_army: {action:?}");
    }
}

/// Training on the named shipped scenarios with `config`, seed 1, writing nothing.
fn options(names: &[&str], config: TrainConfig, steps: u64) -> TrainOptions {
    let scenarios: Vec<_> = names.iter().map(|n| common::scenario(n)).collect();
    let run = RunConfig::new(
        names.iter().map(|n| n.to_string()).collect(),
        scenarios[0].features.clone(),
        steps,
        1,
        "tiny".into(),
        None,
        config,
    );
    TrainOptions::new(&run, scenarios, None, 2, Device::flex().autodiff())
}

fn tiny_run(dir: &std::path::Path, config: TrainConfig, steps: u64) -> anyhow::Result<Trainer> {
    let trainer = Trainer::new(TrainOptions {
        out: Some(dir.to_path_buf()),
        ..options(&["4m"], config, steps)
    })?;
    Ok(trainer.run(&Unwatched)?.0)
}

#[test]
fn a_seeded_run_writes_its_directory_and_repeats_exactly() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 32;
    let (a, b) = (common::fresh_dir("run-a"), common::fresh_dir("run-b"));
    let trainer = tiny_run(&a, config.clone(), 1_500).unwrap();
    tiny_run(&b, config, 1_500).unwrap();
    assert!(trainer.updates() >= 200, "{} updates", trainer.updates());
    for file in [
        run::CONFIG_FILE,
        run::MODEL_FILE,
        run::CHECKPOINT_FILE,
        run::METRICS_FILE,
        run::EVAL_FILE,
    ] {
        assert!(a.join(file).exists(), "{file}");
    }
    // Same seed, same run (model files differ only in burn's random parameter ids).
    for file in [
        run::CONFIG_FILE,
        run::CHECKPOINT_FILE,
        run::METRICS_FILE,
        run::EVAL_FILE,
    ] {
        let same = std::fs::read(a.join(file)).unwrap() == std::fs::read(b.join(file)).unwrap();
        assert!(same, "{file} differs between two runs with the same seed");
    }
    let metrics = std::fs::read_to_string(a.join(run::METRICS_FILE)).unwrap();
    assert!(metrics.starts_with(
        "env_step,episode,scenario,reward,outcome,length,units,epsilon,mean_loss,mean_q,\
         no_op,select_rect,select_army,attack_screen,move_screen,attack_on_enemy,\
         select_army_gap,function_spread,screen_spread,screen2_spread,greedy_no_op,\
         greedy_select_rect,greedy_select_army,greedy_attack_screen,greedy_move_screen\n"
    ));
    assert_eq!(metrics.lines().count() as u64, trainer.episodes() + 1);
    let last: Vec<&str> = metrics.lines().last().unwrap().split(',').collect();
    assert!(
        !last[8].is_empty() && !last[9].is_empty(),
        "loss and Q are recorded once learning runs: {last:?}"
    );
    let spread: f32 = last[18].parse().unwrap();
    assert!(spread > 0.0, "the screen head's Q values are not constant");

    // The saved model plays exactly as the one in memory did.
    let scenario = common::scenario("4m");
    let rows: Vec<eval::EvalRow> =
        serde_json::from_str(&std::fs::read_to_string(a.join(run::EVAL_FILE)).unwrap()).unwrap();
    let model = Model::load(&a, &Device::flex()).unwrap();
    let adapted = model.adapt(&scenario);
    let spec = EvalSpec {
        episodes: 32,
        seed: 2,
        threads: 2,
    };
    let again =
        skirmish::agent::evaluate_policy(&model.policy(&adapted), &adapted, "trained", spec, 0.0)
            .unwrap();
    assert_eq!(again, rows[0]);

    // Starting from it: same network required, weights carried over.
    let mut other = TrainConfig::tiny();
    other.network.dense = vec![8];
    let refused = Trainer::new(TrainOptions {
        init_from: Some(a.clone()),
        ..options(&["4m"], other, 10)
    });
    assert!(
        refused
            .err()
            .unwrap()
            .to_string()
            .contains("--init-from needs the same preset")
    );
}

#[test]
fn a_patchifying_network_trains_repeatably_and_plays_back_as_saved() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 16;
    // cpu84's design on the tiny screen: 2 x 2 patches, the trunk at 4x4.
    config.network.trunk[0] = skirmish::agent::config::ConvBlock::new(2, &[2]).strided(2);
    let (a, b) = (common::fresh_dir("patch-a"), common::fresh_dir("patch-b"));
    tiny_run(&a, config.clone(), 800).unwrap();
    tiny_run(&b, config, 800).unwrap();
    for file in [run::METRICS_FILE, run::EVAL_FILE] {
        let same = std::fs::read(a.join(file)).unwrap() == std::fs::read(b.join(file)).unwrap();
        assert!(same, "{file} differs between two runs with the same seed");
    }
    let rows: Vec<eval::EvalRow> =
        serde_json::from_str(&std::fs::read_to_string(a.join(run::EVAL_FILE)).unwrap()).unwrap();
    let model = Model::load(&a, &Device::flex()).unwrap();
    let adapted = model.adapt(&common::scenario("4m"));
    let policy = model.policy(&adapted);
    let again =
        skirmish::agent::evaluate_policy(&policy, &adapted, "trained", spec(16, 2), 0.0).unwrap();
    assert_eq!(again, rows[0]);
}

#[test]
fn a_diverging_loss_stops_the_run_and_keeps_the_last_checkpoint() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.learning.learning_rate = 1e30;
    config.checkpoint_every = 100;
    let dir = common::fresh_dir("diverge");
    let error = tiny_run(&dir, config.clone(), 5_000)
        .err()
        .expect("the run must stop");
    assert!(
        error
            .to_string()
            .contains("training stopped, the last checkpoint is kept"),
        "{error}"
    );
    let info: run::CheckpointInfo =
        toml::from_str(&std::fs::read_to_string(dir.join(run::CHECKPOINT_FILE)).unwrap()).unwrap();
    assert!(!info.finished && info.env_steps >= 100);
    let fresh = QNetwork::new(&config.network, 6, &Device::flex(), 0);
    run::load_network(&dir.join(run::MODEL_FILE), fresh).expect("the last checkpoint loads");
}

#[test]
fn several_scenarios_are_drawn_per_episode_and_others_refused() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 4;
    let dir = common::fresh_dir("multi");
    let trainer = Trainer::new(TrainOptions {
        seed: 4,
        out: Some(dir.clone()),
        ..options(&["4m", "8m"], config.clone(), 400)
    })
    .unwrap();
    let (_, rows) = trainer.run(&Unwatched).unwrap();
    assert_eq!(rows.len(), 2, "one evaluation row per training scenario");
    let metrics = std::fs::read_to_string(dir.join(run::METRICS_FILE)).unwrap();
    assert!(
        metrics.contains(",4m,") && metrics.contains(",8m,"),
        "both scenarios played"
    );

    let mixed = Trainer::new(options(&["8m", "8s"], config, 10));
    assert!(
        mixed
            .err()
            .unwrap()
            .to_string()
            .contains("different feature layers")
    );
}

#[test]
fn a_short_training_run_leaves_the_no_op_fixed_point_and_beats_the_idle_player() {
    let _turn = serial();
    // On 32z the idle player (NA) nearly never wins (0.000 in 1,000 episodes) and any
    // army that attacks does better (RA 0.337): a policy stuck at "do nothing" fails.
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 100;
    let trainer = Trainer::new(options(&["32z"], config, 4_000)).unwrap();
    let (_, rows) = trainer.run(&Unwatched).unwrap();
    let trained = &rows[0];
    let mut scenario = common::scenario("32z");
    scenario.screen_size = TrainConfig::tiny().network.screen_size;
    let idle = eval::evaluate(
        &scenario,
        "NA",
        &|seed| Scripted::Na.player(seed),
        spec(trained.episodes, 2),
        &Unwatched,
        None,
    )
    .unwrap();
    eprintln!(
        "32z, tiny preset, 4,000 steps: trained {:.3}, NA {:.3}",
        trained.score, idle.score
    );
    assert!(
        trained.score >= idle.score + 0.04,
        "trained {:.3} vs NA {:.3} on the same {} episodes",
        trained.score,
        idle.score,
        trained.episodes
    );
}

/// Mean share of attack clicks on an enemy pixel over the episodes of `steps` env steps
/// in the random warm-up (every step explores).
fn attack_on_enemy_while_exploring(config: TrainConfig, steps: u64) -> f32 {
    let mut trainer = Trainer::new(options(&["4m"], config, steps)).unwrap();
    let mut shares = Vec::new();
    while trainer.env_steps() < steps {
        let rows = trainer.step().unwrap();
        shares.extend(rows.iter().filter_map(|r| r.attack_on_enemy));
    }
    assert!(!shares.is_empty(), "episodes with attack clicks ended");
    shares.iter().sum::<f32>() / shares.len() as f32
}

#[test]
fn a_guide_replaces_random_exploring_actions_with_its_own() {
    let _turn = serial();
    let mut guided = TrainConfig::tiny();
    guided.exploration.guide = Scripted::Awn;
    guided.exploration.guide_share = 1.0;
    let steps = guided.learning.learning_starts;
    let (random, guided) = (
        attack_on_enemy_while_exploring(TrainConfig::tiny(), steps),
        attack_on_enemy_while_exploring(guided, steps),
    );
    // AWN clicks the weakest enemy pixel; a uniform pixel is rarely an enemy's.
    assert!(
        guided > 0.95 && random < 0.3,
        "attack clicks on an enemy: guided {guided:.2}, random {random:.2}"
    );
}

#[test]
fn a_run_with_a_moving_average_delivers_it_and_trains_as_without() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 4;
    let train = |ema_decay| {
        let mut config = config.clone();
        config.learning.ema_decay = ema_decay;
        let trainer = Trainer::new(options(&["4m"], config, 1_500)).unwrap();
        trainer.run(&Unwatched).unwrap().0
    };
    let (plain, averaged) = (train(0.0), train(0.9));
    let states = common::observed_states("4m", &plain.policy().input, 6);
    let probe: Vec<&SparseState> = states.iter().collect();
    let q = |policy: Policy| policy.q_values(&probe);
    assert_eq!(
        q(averaged.policy()),
        q(plain.policy()),
        "the average neither acts nor gives TD targets"
    );
    assert_eq!(q(plain.delivered_policy()), q(plain.policy()));
    assert_ne!(
        q(averaged.delivered_policy()),
        q(averaged.policy()),
        "the run delivers the average, not the online network"
    );
}

#[test]
fn a_validated_run_delivers_its_best_validated_networks_and_keeps_its_last() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 16;
    config.validation = ValidationConfig {
        every: 1_000,
        episodes: 16,
    };
    let dir = common::fresh_dir("validated");
    let steps = 3_500;
    let trainer = Trainer::new(TrainOptions {
        out: Some(dir.clone()),
        ..options(&["32z"], config.clone(), steps)
    })
    .unwrap();
    let (trainer, rows) = trainer.run(&Unwatched).unwrap();
    let validations = trainer.validations();
    let at: Vec<u64> = validations.iter().map(|v| v.env_step).collect();
    assert_eq!(
        at,
        [1_000, 2_000, 3_000, 3_504],
        "every 1,000 env steps and at the end"
    );
    let written: Vec<Validation> =
        serde_json::from_str(&std::fs::read_to_string(dir.join(run::VALIDATION_FILE)).unwrap())
            .unwrap();
    assert_eq!(written, validations);
    let best = validations.iter().fold(
        &validations[0],
        |b, v| if v.score > b.score { v } else { b },
    );
    let info = run::read_checkpoint(&dir).unwrap().unwrap();
    assert_eq!(info.model_env_step, Some(best.env_step));

    // The model file holds the networks that scored best: validated again, they score
    // the same; the last networks score what the last validation did.
    let check = options(&["32z"], config, steps);
    let score_of = |which| {
        let model = Model::load_networks(&dir, which, &Device::flex()).unwrap();
        let scenario = model.adapt(&check.scenarios[0]);
        validate_policy(&model.policy(&scenario), &check, 0)
            .unwrap()
            .score
    };
    assert_eq!(score_of(run::Networks::Delivered), best.score);
    assert_eq!(
        score_of(run::Networks::Last),
        validations.last().unwrap().score
    );
    // The final evaluation (episodes of seed + 1) scored the delivered model.
    let eval: Vec<skirmish::eval::EvalRow> =
        serde_json::from_str(&std::fs::read_to_string(dir.join(run::EVAL_FILE)).unwrap()).unwrap();
    assert_eq!(eval, rows);
    let final_evaluation_of = |which| {
        let model = Model::load_networks(&dir, which, &Device::flex()).unwrap();
        let scenario = model.adapt(&check.scenarios[0]);
        let policy = model.policy(&scenario);
        evaluate_policy(&policy, &scenario, "trained", spec(16, check.seed + 1), 0.0).unwrap()
    };
    assert_eq!(final_evaluation_of(run::Networks::Delivered), rows[0]);

    // Validating draws nothing from the trainer's streams: without it the run trains the
    // same last networks.
    let mut unvalidated = check.config.clone();
    unvalidated.validation = ValidationConfig::default();
    let plain = Trainer::new(options(&["32z"], unvalidated, steps)).unwrap();
    let (_, plain_rows) = plain.run(&Unwatched).unwrap();
    assert_eq!(final_evaluation_of(run::Networks::Last), plain_rows[0]);
}
