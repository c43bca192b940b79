//! The learning agent: replay, losses, acting, network, checkpoints, devices, learning.

mod common;

use std::sync::Arc;

use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use skirmish::agent::action::{ComponentAction, masked_argmax};
use skirmish::agent::config::{LossFormula, TrainConfig};
use skirmish::agent::learner::{Learner, LossInputs, component_loss, state_batch};
use skirmish::agent::network::{QNetwork, scale_gradient};
use skirmish::agent::policy::{InputSpec, Policy, random_decision};
use skirmish::agent::replay::{PriorityConfig, ReplayMemory, SumTree, Transition};
use skirmish::agent::run::{self, Model};
use skirmish::agent::{TrainOptions, Trainer};
use skirmish::env::{Env, SparseState};
use skirmish::eval;
use skirmish::players::Scripted;

/// burn's Flex backend spreads work over the process-wide rayon pool, and how a parallel
/// float reduction splits depends on what else runs there; the tests of this binary
/// take turns so that a seeded run repeats bit for bit, as it does in its own process.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

fn close(a: f32, b: f32, tolerance: f32) -> bool {
    (a - b).abs() <= tolerance * (1.0 + b.abs())
}

fn tensor2(rows: &[[f32; 3]], device: &Device) -> Tensor<2> {
    let flat: Vec<f32> = rows.iter().flatten().copied().collect();
    Tensor::from_data(TensorData::new(flat, [rows.len(), 3]), device)
}

fn tensor1(values: &[f32], device: &Device) -> Tensor<1> {
    Tensor::from_data(TensorData::new(values.to_vec(), [values.len()]), device)
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

#[test]
fn sum_tree_sums_updates_and_finds() {
    let _turn = serial();
    let mut tree = SumTree::new(5);
    for (i, p) in [1.0, 2.0, 3.0, 4.0, 0.0].into_iter().enumerate() {
        tree.set(i, p);
    }
    assert_eq!(tree.total(), 10.0);
    assert_eq!(tree.find(0.5), 0);
    assert_eq!(tree.find(1.0), 1);
    assert_eq!(tree.find(2.999), 1);
    assert_eq!(tree.find(3.0), 2);
    assert_eq!(tree.find(9.999), 3);
    tree.set(1, 0.5);
    assert_eq!(tree.total(), 8.5);
    assert_eq!(tree.get(1), 0.5);
    assert_eq!(tree.find(1.2), 1);
    assert_eq!(tree.find(1.6), 2);
}

fn transition(state: &Arc<SparseState>, reward: f32) -> Transition {
    Transition {
        state: state.clone(),
        action: ComponentAction {
            function: 0,
            screen: 0,
            screen2: 0,
        },
        reward,
        next_state: state.clone(),
        next_available: 1,
        terminal: false,
    }
}

fn empty_state() -> Arc<SparseState> {
    Arc::new(SparseState {
        size: 4,
        cells: Box::new([]),
        codes: Box::new([]),
    })
}

#[test]
fn prioritized_sampling_is_proportional_to_priority_alpha() {
    let _turn = serial();
    let config = PriorityConfig {
        alpha: 0.6,
        beta_start: 0.4,
        epsilon: 0.0,
    };
    let mut memory = ReplayMemory::new(4, Some(config));
    let state = empty_state();
    for _ in 0..4 {
        memory.push(transition(&state, 0.0));
    }
    let td = [1.0f32, 2.0, 4.0, 8.0];
    memory.update_priorities(&[0, 1, 2, 3], &td);
    let mass: Vec<f64> = td.iter().map(|&e| (e as f64).powf(0.6)).collect();
    let total: f64 = mass.iter().sum();
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let mut counts = [0u32; 4];
    let draws = 100_000;
    for _ in 0..draws / 32 {
        for i in memory.sample(32, 0.4, &mut rng).indices {
            counts[i] += 1;
        }
    }
    let n: u32 = counts.iter().sum();
    for i in 0..4 {
        let expected = mass[i] / total;
        let seen = counts[i] as f64 / n as f64;
        assert!(
            (seen - expected).abs() < 0.01,
            "index {i}: drawn {seen:.4}, expected {expected:.4}"
        );
        assert!((memory.probability(i) - expected).abs() < 1e-9);
    }
}

#[test]
fn batches_are_stratified_and_weights_normalised() {
    let _turn = serial();
    let mut memory = ReplayMemory::new(8, Some(PriorityConfig::default()));
    let state = empty_state();
    for _ in 0..8 {
        memory.push(transition(&state, 0.0));
    }
    // Equal priorities: stratified sampling of 8 from 8 takes each index exactly once.
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let mut indices = memory.sample(8, 0.4, &mut rng).indices;
    indices.sort();
    assert_eq!(indices, (0..8).collect::<Vec<_>>());

    memory.update_priorities(
        &[0, 1, 2, 3, 4, 5, 6, 7],
        &[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 9.0],
    );
    let beta = 0.5;
    let sample = memory.sample(8, beta, &mut rng);
    let raw = |i: usize| (8.0 * memory.probability(i)).powf(-beta);
    let max = sample.indices.iter().map(|&i| raw(i)).fold(0.0, f64::max);
    for (&i, &w) in sample.indices.iter().zip(&sample.weights) {
        assert!(close(w, (raw(i) / max) as f32, 1e-5), "weight of {i}");
    }
    assert!(sample.weights.iter().any(|&w| w == 1.0));
    assert!(sample.weights.iter().all(|&w| w > 0.0 && w <= 1.0));
}

#[test]
fn new_transitions_get_the_maximum_priority() {
    let _turn = serial();
    let mut memory = ReplayMemory::new(3, Some(PriorityConfig::default()));
    let state = empty_state();
    memory.push(transition(&state, 0.0));
    memory.push(transition(&state, 0.0));
    memory.update_priorities(&[0, 1], &[5.0, 0.1]);
    memory.push(transition(&state, 0.0));
    assert!(close(
        memory.probability(2) as f32,
        memory.probability(0) as f32,
        1e-6
    ));
    // Full: the oldest slot is overwritten.
    memory.push(transition(&state, 7.0));
    assert_eq!(memory.len(), 3);
    assert_eq!(memory.get(0).reward, 7.0);
}

/// Two transitions: a select_rect (all three components used) that is not terminal, and
/// an attack (function + screen) that is terminal. Next actions: attack, then no_op.
fn loss_case(device: &Device) -> LossInputs {
    LossInputs {
        taken_q: tensor2(&[[1.0, 2.0, 3.0], [0.5, 4.0, 9.0]], device),
        next_q: tensor2(&[[2.0, 4.0, 100.0], [7.0, 7.0, 7.0]], device),
        taken_mask: tensor2(&[[1.0, 1.0, 1.0], [1.0, 1.0, 0.0]], device),
        next_mask: tensor2(&[[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]], device),
        reward: tensor1(&[1.0, 2.0], device),
        terminal: tensor1(&[0.0, 1.0], device),
        weight: tensor1(&[0.5, 1.0], device),
    }
}

fn huber(x: f32) -> f32 {
    if x.abs() <= 1.0 {
        0.5 * x * x
    } else {
        x.abs() - 0.5
    }
}

#[test]
fn loss_formulas_match_hand_computed_values() {
    let _turn = serial();
    let device = Device::flex();
    let gamma = 0.5;
    // Transition 0: y = 1 + 0.5 * (2 + 4) / 2 = 2.5; transition 1 (terminal): y = 2.
    let cases = [
        (
            LossFormula::AvgYComparedToComponents,
            // 0: w 0.5 on (2.5 - 1, 2.5 - 2, 2.5 - 3); 1: (2 - 0.5, 2 - 4), screen2 masked.
            (huber(0.75) + huber(0.25) + huber(-0.25) + huber(1.5) + huber(-2.0)) / 2.0,
            vec![(1.5 + 0.5 + 0.5) / 3.0, (1.5 + 2.0) / 2.0],
        ),
        (
            LossFormula::AvgYComparedToAvgPrediction,
            // 0: mean Q = 2, 0.5 * (2.5 - 2); 1: mean Q over used = 2.25, 2 - 2.25.
            (huber(0.25) + huber(-0.25)) / 2.0,
            vec![(1.5 + 0.5 + 0.5) / 3.0, (1.5 + 2.0) / 2.0],
        ),
        (
            LossFormula::PairwiseComponentComparison,
            // 0: y_d = 1 + 0.5 q'_d = (2, 3, 51); 1: y_d = 2 (terminal).
            (huber(0.5) + huber(0.5) + huber(24.0) + huber(1.5) + huber(-2.0)) / 2.0,
            vec![(1.0 + 1.0 + 48.0) / 3.0, (1.5 + 2.0) / 2.0],
        ),
    ];
    for (formula, expected_loss, expected_td) in cases {
        let (loss, td) = component_loss(formula, loss_case(&device), gamma, 1.0);
        let loss = values(loss)[0];
        assert!(
            close(loss, expected_loss, 1e-5),
            "{}: loss {loss} vs {expected_loss}",
            formula.name()
        );
        for (a, b) in values(td).iter().zip(&expected_td) {
            assert!(close(*a, *b, 1e-5), "{}: td {a} vs {b}", formula.name());
        }
    }
}

#[test]
fn masked_argmax_never_picks_an_unavailable_function() {
    let _turn = serial();
    let q = [5.0, 1.0, 9.0, 2.0, 2.0];
    assert_eq!(masked_argmax(&q, 0b11111), 2);
    assert_eq!(masked_argmax(&q, 0b00011), 0);
    assert_eq!(masked_argmax(&q, 0b11010), 3, "ties go to the first index");
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    for bits in 1u8..32 {
        let q: Vec<f32> = (0..5)
            .map(|i| ((i * 7 + bits as usize) % 5) as f32)
            .collect();
        assert!(bits & (1 << masked_argmax(&q, bits)) != 0);
        let random = random_decision(bits, 8, &mut rng);
        assert!(bits & (1 << random.action.function) != 0);
        assert!(random.action.screen < 64 && random.action.screen2 < 64);
    }
}

#[test]
fn gradient_scaling_passes_values_and_scales_gradients() {
    let _turn = serial();
    let device = Device::flex().autodiff();
    let x = Tensor::<1>::from_floats([1.0, -2.0, 3.0], &device).require_grad();
    let y = scale_gradient(x.clone(), 0.25);
    assert_eq!(values(y.clone().inner()), vec![1.0, -2.0, 3.0]);
    let grads = (y * 2.0).sum().backward();
    assert_eq!(values(x.grad(&grads).unwrap()), vec![0.5, 0.5, 0.5]);
}

fn tiny_input(scenario: &skirmish::scenario::Scenario) -> InputSpec {
    InputSpec {
        features: scenario.features.clone(),
        channels: skirmish::env::channels(&scenario.features),
        size: TrainConfig::tiny().network.screen_size as usize,
    }
}

/// A few observed states of 4m at the tiny preset's screen size.
fn observed_states(input: &InputSpec, count: usize) -> Vec<SparseState> {
    let mut scenario = common::scenario("4m");
    scenario.screen_size = input.size as u32;
    let mut env = Env::new(scenario, 5);
    let mut player = Scripted::Ra.player(1);
    let mut step = env.reset();
    (0..count)
        .map(|_| {
            let state = SparseState::from_compact(&step.observation.compact(&input.features));
            step = env.step(&player.act(&step.observation)).unwrap();
            state
        })
        .collect()
}

#[test]
fn dueling_heads_have_the_component_shapes() {
    let _turn = serial();
    let scenario = common::scenario("4m");
    let input = tiny_input(&scenario);
    let device = Device::flex();
    let network = QNetwork::new(&TrainConfig::tiny().network, input.channels, &device, 0);
    let states = observed_states(&input, 3);
    let x = state_batch(
        states.iter(),
        &input.features,
        input.channels,
        input.size,
        &device,
    );
    let q = network.forward(x);
    assert_eq!(q.components[0].dims(), [3, 5]);
    assert_eq!(q.components[1].dims(), [3, input.size * input.size]);
    assert_eq!(q.components[2].dims(), [3, input.size * input.size]);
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
        device.clone(),
        input.clone(),
    );
    let states: Vec<Arc<SparseState>> = observed_states(&input, 9)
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
    let q_of = |net: &QNetwork| Policy::new(net, input.clone()).q_values(&probe);
    let before = q_of(&learner.online);
    for _ in 0..3 {
        let result = learner.learn(&refs, &vec![1.0; refs.len()]);
        assert!(result.loss.is_finite());
        assert_eq!(result.td.len(), refs.len());
    }
    let after = q_of(&learner.online);
    assert_ne!(before, after, "three Adam steps change the Q values");
    assert_eq!(
        q_of(&learner.target),
        before,
        "the target is the copy made at the start"
    );
    learner.update_target();
    assert_eq!(q_of(&learner.target), after);

    let dir = tempdir("checkpoint");
    run::save_checkpoint(
        &dir,
        &learner.online,
        &run::CheckpointInfo {
            env_steps: 1,
            episodes: 0,
            finished: true,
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

fn tempdir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("skirmish-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
    sparse.write_tensor(&scenario.features, &mut from_sparse);
    assert_eq!(from_sparse, compact.to_tensor(&scenario.features));
    assert!(
        sparse.bytes() * 10 < compact.codes.len(),
        "sparse {} bytes vs compact {}",
        sparse.bytes(),
        compact.codes.len()
    );
}

#[test]
fn config_files_override_presets_and_locate_errors() {
    let _turn = serial();
    let base = TrainConfig::cpu();
    let config = TrainConfig::from_toml(
        &base,
        "envs = 4\n[learning]\nloss = \"pairwise_component_comparison\"\nbatch_size = 16\n",
        "run.toml",
    )
    .unwrap();
    assert_eq!(config.envs, 4);
    assert_eq!(config.learning.batch_size, 16);
    assert_eq!(
        config.learning.loss,
        LossFormula::PairwiseComponentComparison
    );
    assert_eq!(config.network, base.network);

    let error = TrainConfig::from_toml(&base, "[learning]\n\nbatch_size = \"big\"\n", "run.toml")
        .unwrap_err();
    assert_eq!(
        (error.file.as_str(), error.line, error.field.as_str()),
        ("run.toml", 3, "learning.batch_size")
    );
    let error = TrainConfig::from_toml(&base, "[replay]\nsize = 3\n", "run.toml").unwrap_err();
    assert_eq!((error.line, error.field.as_str()), (2, "replay.size"));
    assert!(error.message.contains("unknown"), "{error}");
    let error = TrainConfig::from_toml(&base, "[network]\npool = 0\n", "run.toml").unwrap_err();
    assert_eq!((error.line, error.field.as_str()), (2, "network.pool"));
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
    let input = tiny_input(&scenario);
    let cpu = Device::flex();
    let network = QNetwork::new(&TrainConfig::tiny().network, input.channels, &cpu, 0);
    let on_gpu = burn::module::Module::to_device(network.clone(), &gpu);
    let states = observed_states(&input, 4);
    let probe: Vec<&SparseState> = states.iter().collect();
    let a = Policy::new(&network, input.clone()).q_values(&probe);
    let b = Policy::new(&on_gpu, input.clone()).q_values(&probe);
    for (ra, rb) in a.iter().zip(&b) {
        for (ca, cb) in ra.iter().zip(rb) {
            for (x, y) in ca.iter().zip(cb) {
                assert!(close(*x, *y, 1e-3), "cpu {x} vs wgpu {y}");
            }
        }
    }
}

#[test]
fn the_learner_finds_the_best_function_and_pixel_of_a_contextual_bandit() {
    let _turn = serial();
    // One-step episodes on real observations: select_army pays 1, attack_screen pays 2 at
    // one pixel and 0.2 elsewhere, the rest 0. Gradient steps must rank them.
    let scenario = common::scenario("4m");
    let input = tiny_input(&scenario);
    let config = TrainConfig::tiny();
    let device = Device::flex().autodiff();
    let network = QNetwork::new(&config.network, input.channels, &device, 3);
    let mut learner = Learner::new(network, config.learning.clone(), device, input.clone());
    let states: Vec<Arc<SparseState>> = observed_states(&input, 20)
        .into_iter()
        .map(Arc::new)
        .collect();
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    let goal = 10u32;
    let pixels = (input.size * input.size) as u32;
    for _ in 0..400 {
        let batch: Vec<Transition> = (0..32)
            .map(|_| {
                use rand::RngExt;
                let state = states[rng.random_range(0..states.len())].clone();
                // Off-policy data: attacks, and the paying pixel, over-represented.
                let function = if rng.random_bool(0.5) {
                    3
                } else {
                    rng.random_range(0..5u8)
                };
                let screen = if rng.random_bool(0.25) {
                    goal
                } else {
                    rng.random_range(0..pixels)
                };
                let reward = match function {
                    2 => 1.0,
                    3 if screen == goal => 2.0,
                    3 => 0.2,
                    _ => 0.0,
                };
                Transition {
                    next_state: state.clone(),
                    state,
                    action: ComponentAction {
                        function,
                        screen,
                        screen2: 0,
                    },
                    reward,
                    next_available: 0b11111,
                    terminal: true,
                }
            })
            .collect();
        let refs: Vec<&Transition> = batch.iter().collect();
        assert!(
            learner
                .learn(&refs, &vec![1.0; refs.len()])
                .loss
                .is_finite()
        );
    }
    let policy = Policy::new(&learner.online, input.clone());
    for q in policy.q_values(&[&*states[0], &*states[7]]) {
        assert_eq!(
            skirmish::agent::action::argmax(&q[0]),
            2,
            "select_army: {:?}",
            q[0]
        );
        assert!(close(q[0][2], 1.0, 0.15), "Q(select_army) {}", q[0][2]);
        assert_eq!(
            skirmish::agent::action::argmax(&q[1]),
            goal as usize,
            "the paying pixel"
        );
    }
}

/// Training on the named shipped scenarios with `config`, seed 1, writing nothing.
fn options(names: &[&str], config: TrainConfig, steps: u64) -> TrainOptions {
    TrainOptions {
        scenario_names: names.iter().map(|n| n.to_string()).collect(),
        scenarios: names.iter().map(|n| common::scenario(n)).collect(),
        steps,
        seed: 1,
        preset: "tiny".into(),
        config,
        init_from: None,
        out: None,
        threads: 2,
        device: Device::flex().autodiff(),
    }
}

fn tiny_run(dir: &std::path::Path, config: TrainConfig, steps: u64) -> anyhow::Result<Trainer> {
    let trainer = Trainer::new(TrainOptions {
        out: Some(dir.to_path_buf()),
        ..options(&["4m"], config, steps)
    })?;
    Ok(trainer.run(&indicatif::ProgressBar::hidden())?.0)
}

#[test]
fn a_seeded_run_writes_its_directory_and_repeats_exactly() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 32;
    let (a, b) = (tempdir("run-a"), tempdir("run-b"));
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
        "env_step,episode,scenario,reward,outcome,length,units,epsilon,mean_loss,mean_q,no_op,select_rect,select_army,attack_screen,move_screen\n"
    ));
    assert_eq!(metrics.lines().count() as u64, trainer.episodes() + 1);
    let last = metrics.lines().last().unwrap();
    assert!(
        !last.contains(",,"),
        "loss and Q are recorded once learning runs: {last}"
    );

    // The saved model plays exactly as the one in memory did.
    let scenario = common::scenario("4m");
    let rows: Vec<eval::EvalRow> =
        serde_json::from_str(&std::fs::read_to_string(a.join(run::EVAL_FILE)).unwrap()).unwrap();
    let model = Model::load(&a, &Device::flex()).unwrap();
    let adapted = model.adapt(&scenario).unwrap();
    let again = skirmish::agent::evaluate_policy(
        &model.policy(&adapted),
        &adapted,
        "trained",
        32,
        2,
        0.0,
        2,
    )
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
fn a_diverging_loss_stops_the_run_and_keeps_the_last_checkpoint() {
    let _turn = serial();
    let mut config = TrainConfig::tiny();
    config.learning.learning_rate = 1e30;
    config.checkpoint_every = 100;
    let dir = tempdir("diverge");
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
    let dir = tempdir("multi");
    let trainer = Trainer::new(TrainOptions {
        seed: 4,
        out: Some(dir.clone()),
        ..options(&["4m", "8m"], config.clone(), 400)
    })
    .unwrap();
    let (_, rows) = trainer.run(&indicatif::ProgressBar::hidden()).unwrap();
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
