//! The component-action dueling Q network (docs/agent.md, "The algorithm"): a shared
//! convolutional trunk, a value branch, and one advantage branch per action component.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

use super::action::{COMPONENTS, FUNCTION, screen_head_count};
use super::config::NetworkConfig;
use super::greedy::QRow;
use super::kernels::conv::conv_same;
use super::kernels::gradient::scale_gradient;
use super::kernels::norm::batch_norm;
use super::kernels::pool::max_pool;
use crate::env::{FunctionId, patch_position};

/// Convolution, ReLU, batch norm (the order the reference network uses).
#[derive(Module, Debug)]
pub struct ConvUnit {
    conv: Conv2d,
    norm: BatchNorm,
}

impl ConvUnit {
    /// `stride` > 1: a patchifying unit, whose kernel is its stride.
    fn new(inputs: usize, filters: usize, kernel: usize, stride: usize, device: &Device) -> Self {
        let padding = match stride {
            1 => PaddingConfig2d::Same,
            _ => PaddingConfig2d::Valid,
        };
        Self {
            conv: Conv2dConfig::new([inputs, filters], [kernel, kernel])
                .with_stride([stride, stride])
                .with_padding(padding)
                .init(device),
            norm: BatchNormConfig::new(filters).init(device),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        batch_norm(&self.norm, convolve(&self.conv, x, true))
    }
}

/// `conv` applied to `x`, through a ReLU when `apply_relu`. A convolution whose kernel
/// is its stride (every 1x1 one, and a patchifying first block, whose input arrives cut
/// into patches: `InputSpec::patch`) is one matrix product per image, [F, C k k] weights
/// times [C k k, pixels] inputs: on burn Flex several times faster than its convolution,
/// whose backward builds per-pixel buffers, with the same parameters and sums. The
/// others are "same" convolutions (`kernels::conv`).
fn convolve(conv: &Conv2d, x: Tensor<4>, apply_relu: bool) -> Tensor<4> {
    let pointwise = conv.stride == conv.kernel_size
        && conv.dilation == [1, 1]
        && conv.groups == 1
        && (conv.padding == PaddingConfig2d::Valid || conv.kernel_size == [1, 1]);
    if !pointwise {
        return conv_same(conv, x, apply_relu);
    }
    let [batch, inputs, height, width] = x.dims();
    let weight = conv.weight.val();
    let [filters, ..] = weight.dims();
    let mut y =
        weight
            .reshape([1, filters, inputs])
            .matmul(x.reshape([batch, inputs, height * width]));
    if let Some(bias) = &conv.bias {
        y = y + bias.val().reshape([1, filters, 1]);
    }
    let y = y.reshape([batch, filters, height, width]);
    if apply_relu { relu(y) } else { y }
}

/// Parallel convolutions of different kernel sizes over the same input, concatenated.
#[derive(Module, Debug)]
pub struct ParallelBlock {
    units: Vec<ConvUnit>,
}

impl ParallelBlock {
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        Tensor::cat(self.units.iter().map(|u| u.forward(x.clone())).collect(), 1)
    }
}

/// Dense layers with ReLU over the pooled trunk, then a linear output layer.
#[derive(Module, Debug)]
pub struct DenseBranch {
    hidden: Vec<Linear>,
    output: Linear,
}

impl DenseBranch {
    fn new(inputs: usize, config: &NetworkConfig, outputs: usize, device: &Device) -> Self {
        let mut width = inputs;
        let hidden = config
            .dense
            .iter()
            .map(|&units| {
                let layer = LinearConfig::new(width, units).init(device);
                width = units;
                layer
            })
            .collect();
        Self {
            hidden,
            output: LinearConfig::new(width, outputs).init(device),
        }
    }

    /// `pooled`: `[batch, inputs]`.
    fn forward(&self, pooled: Tensor<2>) -> Tensor<2> {
        let mut h = pooled;
        for layer in &self.hidden {
            h = relu(layer.forward(h));
        }
        self.output.forward(h)
    }
}

/// A 3x3 convolution unit, then a 1x1 convolution to one advantage per pixel and head.
/// Over a trunk that shrank the picture f-fold, the 1x1 convolution gives each coarse
/// pixel the f x f screen pixels it covers (a sub-pixel convolution, Shi et al. 2016),
/// and a 1x1 convolution of the input layers adds what each screen pixel itself holds:
/// a unit there or not, whose, how hurt. So a click can single out one Marine while
/// every convolution but one 1x1 runs at the coarse size. The advantages then come in
/// the input's patch order (`QValues::patch`), which costs no reordering here.
#[derive(Module, Debug)]
pub struct ScreenBranch {
    unit: ConvUnit,
    output: Conv2d,
    /// `None` when the trunk keeps the screen's size.
    input_skip: Option<Conv2d>,
}

impl ScreenBranch {
    fn new(
        inputs: usize,
        channels: usize,
        config: &NetworkConfig,
        heads: usize,
        device: &Device,
    ) -> Self {
        let (filters, f) = (config.screen_filters, config.patch());
        Self {
            unit: ConvUnit::new(inputs, filters, 3, 1, device),
            output: Conv2dConfig::new([filters, heads * f * f], [1, 1]).init(device),
            input_skip: (f > 1).then(|| Conv2dConfig::new([channels, heads], [1, 1]).init(device)),
        }
    }

    /// `trunk`: `[batch, filters, S/f, S/f]`; `input`: `[batch, channels f f, S/f, S/f]`.
    /// `[batch, heads, S*S]`, pixels in patch order.
    fn forward(&self, trunk: Tensor<4>, input: &Tensor<4>) -> Tensor<3> {
        let coarse = convolve(&self.output, self.unit.forward(trunk), false);
        let Some(skip) = &self.input_skip else {
            return coarse.flatten(2, 3);
        };
        let [batch, outputs, size, _] = coarse.dims();
        let [heads, channels, ..] = skip.weight.dims();
        let screen = outputs / heads * size * size;
        // Coarse channel (h, dy, dx) at coarse pixel p is head h at patch position
        // (dy, dx, p), and so is input channel (c, dy, dx): both are already in order, and
        // the skip is a 1x1 convolution over the input's f f stacked coarse pictures.
        let stacked = input
            .clone()
            .reshape([batch, channels, screen / size, size]);
        let fine = convolve(skip, stacked, false).reshape([batch, heads, screen]);
        coarse.reshape([batch, heads, screen]) + fine
    }
}

/// Q values per component: `[batch, functions]`, `[batch, heads * S*S]` (head h's pixels
/// at h * S*S..), `[batch, S*S]`; each head's pixels in the input's patch order.
#[derive(Debug, Clone)]
pub(crate) struct QValues {
    pub(crate) components: [Tensor<2>; COMPONENTS],
    /// The screen's side S and the input's patch side f (`env::patch_position`).
    size: usize,
    patch: usize,
}

impl QValues {
    /// Where the component output `index` (head h, screen pixel p: h S^2 + p, as
    /// `ComponentAction::output_index` numbers them) sits in `components`.
    pub(crate) fn position(&self, component: usize, index: usize) -> usize {
        if component == FUNCTION {
            return index;
        }
        let pixels = self.size * self.size;
        let (head, pixel) = (index / pixels, index % pixels);
        head * pixels + patch_position(pixel, self.size, self.patch)
    }

    /// Per state, each component's Q values as plain vectors, pixels in screen order.
    pub(crate) fn rows(self) -> Vec<QRow> {
        let order: Vec<Vec<usize>> = (0..COMPONENTS)
            .map(|d| {
                let [_, width] = self.components[d].dims();
                (0..width).map(|i| self.position(d, i)).collect()
            })
            .collect();
        let columns = self.components.map(|c| {
            let [_, width] = c.dims();
            (
                width,
                c.into_data().try_to_vec::<f32>().expect("f32 Q values"),
            )
        });
        let states = columns[FUNCTION].1.len() / columns[FUNCTION].0;
        (0..states)
            .map(|i| {
                std::array::from_fn(|d| {
                    let (w, v) = &columns[d];
                    let row = &v[i * w..(i + 1) * w];
                    order[d].iter().map(|&j| row[j]).collect()
                })
            })
            .collect()
    }
}

#[derive(Module, Debug)]
pub struct QNetwork {
    trunk: Vec<ParallelBlock>,
    value: DenseBranch,
    function: DenseBranch,
    screen: ScreenBranch,
    screen2: ScreenBranch,
    /// Max-pool kernel (and stride) before the dense branches, which share the pooling.
    pool: usize,
    /// The input's patch side (`InputSpec::patch`).
    patch: usize,
}

/// burn's random initialisers draw from a generator that may be global to the backend;
/// seeding and drawing under one lock keeps an initialisation from interleaving with
/// another (e.g. two trainers in one process), so a seed gives the same weights.
static INITIALISATION: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl QNetwork {
    /// A freshly initialised network; the same seed gives the same weights.
    pub fn new(config: &NetworkConfig, channels: usize, device: &Device, seed: u64) -> Self {
        let _exclusive = INITIALISATION.lock().unwrap_or_else(|e| e.into_inner());
        device.seed(seed);
        Self::build(config, channels, device)
    }

    fn build(config: &NetworkConfig, channels: usize, device: &Device) -> Self {
        let mut width = channels;
        let trunk = config
            .trunk
            .iter()
            .map(|block| {
                let units = block
                    .kernels
                    .iter()
                    .map(|&k| ConvUnit::new(width, block.filters, k, block.stride, device))
                    .collect();
                width = block.filters * block.kernels.len();
                ParallelBlock { units }
            })
            .collect();
        let pooled = (config.trunk_size() / config.pool).pow(2) * width;
        let heads = screen_head_count(config.screen_heads);
        Self {
            trunk,
            value: DenseBranch::new(pooled, config, 1, device),
            function: DenseBranch::new(pooled, config, FunctionId::ALL.len(), device),
            screen: ScreenBranch::new(width, channels, config, heads, device),
            screen2: ScreenBranch::new(width, channels, config, 1, device),
            pool: config.pool,
            patch: config.patch(),
        }
    }

    /// `x`: `[batch, channels, S, S]`, cut into patches (`state_batch`) if the first block
    /// is patchifying.
    pub(crate) fn forward(&self, x: Tensor<4>) -> QValues {
        let mut h = x.clone();
        for block in &self.trunk {
            h = block.forward(h);
        }
        // Gradient scaling where the branches split, so that the trunk's gradient does
        // not grow with the number of heads (1/sqrt 2 value vs. action, 1/N per component).
        // Pooling passes gradients on unscaled, so the dense branches share one pool.
        let per_component = std::f32::consts::FRAC_1_SQRT_2 / COMPONENTS as f32;
        let pooled: Tensor<2> = max_pool(h.clone(), self.pool).flatten(1, 3);
        let screen_input = scale_gradient(h, per_component);
        let value = self.value.forward(scale_gradient(
            pooled.clone(),
            std::f32::consts::FRAC_1_SQRT_2,
        ));
        // Each head is its own dueling combination: Q = V + A - mean(A) over its outputs.
        let duel = |a: Tensor<3>| {
            let [batch, heads, outputs] = a.dims();
            let mean = a.clone().mean_dim(2);
            (value.clone().reshape([batch, 1, 1]) + a - mean).reshape([batch, heads * outputs])
        };
        let function = self.function.forward(scale_gradient(pooled, per_component));
        let [batch, functions] = function.dims();
        let [.., coarse] = x.dims();
        QValues {
            size: coarse * self.patch,
            patch: self.patch,
            components: [
                duel(function.reshape([batch, 1, functions])),
                duel(self.screen.forward(screen_input.clone(), &x)),
                duel(self.screen2.forward(screen_input, &x)),
            ],
        }
    }

    /// A copy that stays as it is: a clone shares BatchNorm's running statistics, which
    /// training updates in place.
    pub fn snapshot(&self) -> Self {
        self.valid()
    }

    /// One step of an exponential moving average of `current`'s parameters and running
    /// statistics: each becomes `decay * self + (1 - decay) * current`.
    pub fn averaged_toward(self, current: &QNetwork, decay: f64) -> Self {
        struct Average {
            current: std::vec::IntoIter<Tensor<1>>,
            decay: f64,
        }
        impl ModuleMapper for Average {
            fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let current = self.current.next().expect("the same architecture");
                let decay = self.decay;
                param.map(|mine| {
                    let current = current.reshape(mine.shape());
                    mine.mul_scalar(decay) + current.mul_scalar(1.0 - decay)
                })
            }
        }
        self.map(&mut Average {
            current: current.valid().flat_parameters().into_iter(),
            decay,
        })
    }

    /// Every parameter and running statistic, flattened, in the module's visiting order.
    fn flat_parameters(&self) -> Vec<Tensor<1>> {
        struct Collect(Vec<Tensor<1>>);
        impl ModuleVisitor for Collect {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                self.0.push(param.val().flatten(0, D - 1));
            }
        }
        let mut collect = Collect(Vec::new());
        self.visit(&mut collect);
        collect.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::action::SCREEN;
    use crate::agent::batch::InputSpec;
    use crate::agent::batch::state_batch;
    use crate::agent::config::{ConvBlock, TrainConfig};
    use crate::agent::test_support::{close, observed_states, scenario, tiny_input, values};

    #[test]
    fn the_moving_average_moves_every_parameter_by_the_decay() {
        let input = tiny_input(&scenario("4m"));
        let (device, config) = (Device::flex(), TrainConfig::tiny().network);
        let average = QNetwork::new(&config, input.channels, &device, 0);
        let current = QNetwork::new(&config, input.channels, &device, 1);
        let flat = |n: &QNetwork| -> Vec<f32> {
            n.flat_parameters().into_iter().flat_map(values).collect()
        };
        let (before, now) = (flat(&average), flat(&current));
        let moved = flat(&average.averaged_toward(&current, 0.25));
        assert_eq!(moved.len(), before.len());
        assert!(before.iter().zip(&now).any(|(a, b)| a != b));
        for ((a, b), m) in before.iter().zip(&now).zip(&moved) {
            assert!(close(*m, 0.25 * a + 0.75 * b, 1e-6), "{m} from {a} and {b}");
        }
    }

    #[test]
    fn patchified_screen_heads_value_each_screen_pixel_in_place() {
        let mut config = TrainConfig::tiny().network;
        config.trunk[0] = ConvBlock::new(2, &[2]).strided(2);
        let scenario = scenario("4m");
        let input = InputSpec::new(scenario.features.clone(), &config);
        let device = Device::flex();
        // Every weight zero but the screen branch's skip of the input layers: its
        // advantages are then the number of input channels set at each pixel.
        struct Zero;
        impl ModuleMapper for Zero {
            fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
                param.map(|t| t.zeros_like())
            }
        }
        let mut network = QNetwork::new(&config, input.channels, &device, 0).map(&mut Zero);
        let skip = network
            .screen
            .input_skip
            .as_mut()
            .expect("a patchifying trunk");
        skip.weight = skip.weight.clone().map(|w| w.ones_like());
        let states = observed_states(&input, 2);
        let rows = network
            .forward(state_batch(states.iter(), &input, &device))
            .rows();
        for (state, row) in states.iter().zip(rows) {
            let lowest = row[SCREEN].iter().copied().fold(f32::MAX, f32::min);
            let raised: Vec<u32> = (0..row[SCREEN].len() as u32)
                .filter(|&p| row[SCREEN][p as usize] > lowest + 0.5)
                .collect();
            assert!(!raised.is_empty());
            assert_eq!(
                raised,
                state.cells.to_vec(),
                "the occupied pixels, in screen order"
            );
        }
    }

    #[test]
    fn dueling_heads_have_the_component_shapes() {
        let input = tiny_input(&scenario("4m"));
        let device = Device::flex();
        let shared = TrainConfig::tiny().network;
        let network = QNetwork::new(&shared, input.channels, &device, 0);
        let states = observed_states(&input, 3);
        let q = network.forward(state_batch(states.iter(), &input, &device));
        let pixels = input.size * input.size;
        assert_eq!(q.components[0].dims(), [3, 5]);
        assert_eq!(q.components[1].dims(), [3, pixels]);
        assert_eq!(q.components[2].dims(), [3, pixels]);
        let per_function = TrainConfig::tiny().with_all_learner_options().network;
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
        assert!(
            close(head_means[0], head_means[1], 1e-4) && close(head_means[1], head_means[2], 1e-4)
        );
    }
}
