//! The learning agent: replay, losses, acting, network, checkpoints, devices, learning.

mod common;

use std::sync::Arc;

use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use skirmish::agent::action::{ComponentAction, masked_argmax};
use skirmish::agent::batch::state_batch;
use skirmish::agent::config::{LossFormula, ScreenHeads, Selection, TrainConfig};
use skirmish::agent::greedy::{GreedyRule, QRow, best_index, first_of_ties};
use skirmish::agent::learner::{Learner, LossInputs, component_loss};
use skirmish::agent::network::{QNetwork, scale_gradient};
use skirmish::agent::policy::{InputSpec, Policy, random_action};
use skirmish::agent::replay::{NStepBuffer, PriorityConfig, ReplayMemory, SumTree, Transition};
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
            // Residuals 0: (2.5 - 1, 2.5 - 2, 2.5 - 3) at w 0.5; 1: (2 - 0.5, 2 - 4) at w 1,
            // screen2 unused. Each component: the mean of w Huber over the transitions
            // that use it (function and screen: both; screen2: transition 0 alone).
            LossFormula::AvgYComparedToComponents,
            (0.5 * huber(1.5) + huber(1.5)) / 2.0
                + (0.5 * huber(0.5) + huber(-2.0)) / 2.0
                + 0.5 * huber(-0.5),
            vec![(1.5 + 0.5 + 0.5) / 3.0, (1.5 + 2.0) / 2.0],
        ),
        (
            // 0: mean Q = 2, residual 0.5 at w 0.5; 1: mean Q over used = 2.25, -0.25.
            LossFormula::AvgYComparedToAvgPrediction,
            (0.5 * huber(0.5) + huber(-0.25)) / 2.0,
            vec![(1.5 + 0.5 + 0.5) / 3.0, (1.5 + 2.0) / 2.0],
        ),
        (
            // 0: y_d = 1 + 0.5 q'_d = (2, 3, 51); 1: y_d = 2 (terminal).
            LossFormula::PairwiseComponentComparison,
            (0.5 * huber(1.0) + huber(1.5)) / 2.0
                + (0.5 * huber(1.0) + huber(-2.0)) / 2.0
                + 0.5 * huber(48.0),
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
        let random = random_action(bits, 8, &mut rng);
        assert!(bits & (1 << random.function) != 0);
        assert!(random.screen < 64 && random.screen2 < 64);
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

/// The reference's greedy rule (function head, one shared screen head), one network.
fn reference_policy(network: &QNetwork, input: &InputSpec) -> Policy {
    let rule = GreedyRule {
        selection: Selection::FunctionHead,
        heads: ScreenHeads::Shared,
        pixels: input.size * input.size,
    };
    Policy::new(network, None, input.clone(), rule)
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
    let shared = TrainConfig::tiny().network;
    let network = QNetwork::new(&shared, input.channels, &device, 0);
    let states = observed_states(&input, 3);
    let q = network.forward(state_batch(states.iter(), &input, &device));
    let pixels = input.size * input.size;
    assert_eq!(q.components[0].dims(), [3, 5]);
    assert_eq!(q.components[1].dims(), [3, pixels]);
    assert_eq!(q.components[2].dims(), [3, pixels]);
    let per_function = TrainConfig::tiny().with_options(true).network;
    let network = QNetwork::new(&per_function, input.channels, &device, 0);
    let q = network.forward(state_batch(states.iter(), &input, &device));
    assert_eq!(
        q.components[1].dims(),
        [3, 3 * pixels],
        "select_rect, attack, move"
    );
    // Each head is its own dueling combination: its advantages average to V.
    let screen = values(q.components[1].clone());
    let head_means: Vec<f32> = screen[..3 * pixels]
        .chunks(pixels)
        .map(|h| h.iter().sum::<f32>() / pixels as f32)
        .collect();
    assert!(close(head_means[0], head_means[1], 1e-4) && close(head_means[1], head_means[2], 1e-4));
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
    let q_of = |net: &QNetwork| reference_policy(net, &input).q_values(&probe);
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
        &learner.target,
        &run::CheckpointInfo {
            env_steps: 1,
            episodes: 0,
            finished: true,
            resume: None,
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
    let states: Vec<Arc<SparseState>> = observed_states(&input, 20)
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
                        screen2: 0,
                    },
                    reward,
                    next_available: 0b11111,
                    terminal: true,
                }
            })
            .collect();
        let refs: Vec<&Transition> = batch.iter().collect();
        let loss = learner.learn(&refs, &vec![1.0; refs.len()]).loss;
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
    let config = TrainConfig::tiny().with_options(true);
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

fn q_row(function: [f32; 5], screen: Vec<f32>, screen2: Vec<f32>) -> QRow {
    [function.to_vec(), screen, screen2]
}

#[test]
fn joint_selection_scores_each_function_by_its_components_valued_by_the_evaluator() {
    let _turn = serial();
    let pixels = 4;
    let rule = |selection, heads| GreedyRule {
        selection,
        heads,
        pixels,
    };
    // Chooser: no_op 1.0 tops the function head; attack's best pixel is 2 (value 3.0).
    let chooser = q_row(
        [1.0, 0.0, 0.5, 0.4, 0.0],
        vec![0.0, 0.0, 3.0, 0.0],
        vec![0.0; 4],
    );
    let reference = rule(Selection::FunctionHead, ScreenHeads::Shared);
    let greedy = reference.choose(&chooser, &chooser, 0b11111, first_of_ties());
    assert_eq!(greedy.action.function, 0, "the function head alone: no_op");
    // Joint, one network: attack = (0.4 + 3.0) / 2 = 1.7 beats no_op 1.0 and
    // select_rect (0 + 3 + 0) / 3 = 1.
    let joint = rule(Selection::Joint, ScreenHeads::Shared);
    let greedy = joint.choose(&chooser, &chooser, 0b11111, first_of_ties());
    assert_eq!((greedy.action.function, greedy.action.screen), (3, 2));
    assert!(close(greedy.scores[3], 1.7, 1e-6) && close(greedy.scores[1], 1.0, 1e-6));
    assert_eq!(greedy.values, [0.4, 3.0, 0.0]);
    // The evaluator values the chooser's pixel: an overestimated pixel does not win.
    let evaluator = q_row(
        [1.0, 0.0, 0.5, 0.4, 0.0],
        vec![0.0, 0.0, 0.2, 0.0],
        vec![0.0; 4],
    );
    let greedy = joint.choose(&chooser, &evaluator, 0b11111, first_of_ties());
    assert_eq!(greedy.action.function, 0, "(0.4 + 0.2) / 2 < 1");
    // Unavailable functions are never chosen, whatever their score.
    let greedy = joint.choose(&chooser, &chooser, 0b00100, first_of_ties());
    assert_eq!(greedy.action.function, 2);
    // Per-function heads: attack reads head 1, move head 2, select_rect head 0.
    let per_function = rule(Selection::Joint, ScreenHeads::PerFunction);
    let mut screen = vec![0.0; 3 * pixels];
    screen[pixels + 1] = 2.0; // attack's best: pixel 1
    screen[2 * pixels + 3] = 5.0; // move's best: pixel 3
    let q = q_row([0.0; 5], screen, vec![0.0; 4]);
    let greedy = per_function.choose(&q, &q, 0b11111, first_of_ties());
    assert_eq!((greedy.action.function, greedy.action.screen), (4, 3));
    let greedy = per_function.choose(&q, &q, 0b01001, first_of_ties());
    assert_eq!((greedy.action.function, greedy.action.screen), (3, 1));
}

#[test]
fn exact_ties_go_to_the_first_index_or_spread_evenly_at_random() {
    let _turn = serial();
    let values = [1.0, 3.0, 0.0, 3.0, 3.0];
    assert_eq!(best_index(&values, |_| true, first_of_ties()), 1);
    assert_eq!(best_index(&values, |i| i != 1, first_of_ties()), 3);
    let mut rng = Pcg64Mcg::seed_from_u64(4);
    let mut counts = [0u32; 5];
    for _ in 0..3000 {
        counts[best_index(&values, |_| true, Some(&mut rng))] += 1;
    }
    assert_eq!(counts[0] + counts[2], 0);
    for i in [1, 3, 4] {
        assert!((900..1100).contains(&counts[i]), "{counts:?}");
    }
}

#[test]
fn n_step_returns_sum_discounted_rewards_and_flush_at_the_end() {
    let _turn = serial();
    let states: Vec<Arc<SparseState>> = (0..6).map(|_| empty_state()).collect();
    let action = ComponentAction {
        function: 0,
        screen: 0,
        screen2: 0,
    };
    let mut buffer = NStepBuffer::new(3, 0.5);
    let mut stored = Vec::new();
    for t in 0..5 {
        let terminal = t == 4;
        stored.extend(buffer.push(
            states[t].clone(),
            action,
            (t + 1) as f32,
            &states[t + 1],
            0b1,
            terminal,
        ));
        if t < 2 {
            assert!(stored.is_empty(), "no transition before 3 rewards");
        }
    }
    // Rewards 1..=5, episode ends after the fifth step.
    let expected = [
        (1.0 + 0.5 * 2.0 + 0.25 * 3.0, 3, false),
        (2.0 + 0.5 * 3.0 + 0.25 * 4.0, 4, false),
        (3.0 + 0.5 * 4.0 + 0.25 * 5.0, 5, true),
        (4.0 + 0.5 * 5.0, 5, true),
        (5.0, 5, true),
    ];
    assert_eq!(stored.len(), expected.len());
    for (i, (t, (reward, next, terminal))) in stored.iter().zip(expected).enumerate() {
        assert!(Arc::ptr_eq(&t.state, &states[i]));
        assert!(Arc::ptr_eq(&t.next_state, &states[next]), "transition {i}");
        assert!(
            close(t.reward, reward, 1e-6),
            "transition {i}: {}",
            t.reward
        );
        assert_eq!(t.terminal, terminal);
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

#[test]
fn a_short_training_run_leaves_the_no_op_fixed_point_and_beats_the_idle_player() {
    let _turn = serial();
    // On 32z the idle player (NA) nearly never wins (0.000 in 1,000 episodes) and any
    // army that attacks does better (RA 0.337): a policy stuck at "do nothing" fails.
    let mut config = TrainConfig::tiny();
    config.eval_episodes = 100;
    let trainer = Trainer::new(options(&["32z"], config, 4_000)).unwrap();
    let (_, rows) = trainer.run(&indicatif::ProgressBar::hidden()).unwrap();
    let trained = &rows[0];
    let mut scenario = common::scenario("32z");
    scenario.screen_size = TrainConfig::tiny().network.screen_size;
    let idle = eval::evaluate(
        &scenario,
        "NA",
        &|seed| Scripted::Na.player(seed),
        trained.episodes,
        2,
        2,
        &indicatif::ProgressBar::hidden(),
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
