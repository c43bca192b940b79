//! Batch normalisation over `[B, C, H, W]` in three passes each way (mean, variance,
//! output; back: the two sums, the input gradient), planes in parallel, where burn's
//! default composes some twenty generic ops with their transposing copies. The formulas
//! are burn's (`batch_norm_train`, `batch_norm`, `batch_norm_train_backward`: the biased
//! batch variance), and the module's running statistics are kept as burn's `BatchNorm`
//! keeps them.

use burn::backend::autodiff::Autodiff;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{AutodiffBackend, Backend, Flex, backend_extension};
use burn::nn::BatchNorm;
use burn::tensor::Tensor;
use rayon::prelude::*;

use super::{dims, flex_tensor, floats, on_flex};

#[backend_extension(Flex, Autodiff)]
pub trait NormKernels: Backend {
    /// `x` normalised with its own per-channel statistics, then scaled by `gamma` and
    /// shifted by `beta`; with the batch mean and biased variance (`[C]`, untracked).
    fn batch_norm_train(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>);

    /// `x` normalised with given statistics (a module's running ones).
    fn batch_norm(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        mean: FloatTensor<Self>,
        variance: FloatTensor<Self>,
        epsilon: f64,
    ) -> FloatTensor<Self>;
}

/// `norm.forward(x)` (burn's `BatchNorm`, running statistics updated alike), with this
/// module's kernels on the CPU.
pub(crate) fn batch_norm(norm: &BatchNorm, x: Tensor<4>) -> Tensor<4> {
    let device = x.device();
    let training = device.is_autodiff() && norm.training.is_enabled();
    // Burn's off the CPU, and for a frozen layer on the training device (whose input
    // still takes gradients).
    if !on_flex(&x) || (device.is_autodiff() && !training) {
        return norm.forward(x);
    }
    type Kernels = burn::backend::Dispatch;
    let (gamma, beta) = (
        norm.gamma.val().into_dispatch(),
        norm.beta.val().into_dispatch(),
    );
    if !training {
        let mean = norm.running_mean.value().to_device(&device).into_dispatch();
        let variance = norm.running_var.value().to_device(&device).into_dispatch();
        let y = Kernels::batch_norm(x.into_dispatch(), gamma, beta, mean, variance, norm.epsilon);
        return Tensor::from_dispatch(y);
    }
    let (y, mean, variance) =
        Kernels::batch_norm_train(x.into_dispatch(), gamma, beta, norm.epsilon);
    let momentum = norm.momentum;
    let update = |running: Tensor<1>, batch: Tensor<1>| {
        running
            .to_device(&device)
            .mul_scalar(1.0 - momentum)
            .add(batch.mul_scalar(momentum))
            .detach()
    };
    let running_mean = norm.running_mean.value_sync();
    norm.running_mean
        .update(update(running_mean, Tensor::from_dispatch(mean)));
    let running_var = norm.running_var.value_sync();
    norm.running_var
        .update(update(running_var, Tensor::from_dispatch(variance)));
    Tensor::from_dispatch(y)
}

/// `[B, C, H W]` of a 4-d shape.
fn planes(shape: &[usize]) -> [usize; 3] {
    assert_eq!(shape.len(), 4, "batch_norm takes 4-d tensors");
    [shape[0], shape[1], shape[2] * shape[3]]
}

/// Sum of `f(i)` over `0..n`, in sixteen lanes (so the compiler vectorises it) added in a
/// fixed order.
fn lane_sum(n: usize, f: impl Fn(usize) -> f32) -> f64 {
    const LANES: usize = 16;
    let mut lanes = [0.0f32; LANES];
    let whole = n / LANES * LANES;
    for start in (0..whole).step_by(LANES) {
        for (l, lane) in lanes.iter_mut().enumerate() {
            *lane += f(start + l);
        }
    }
    let tail: f32 = (whole..n).map(&f).sum();
    lanes.iter().map(|&v| v as f64).sum::<f64>() + tail as f64
}

/// Per plane (image and channel) of `[B, C, H W]`, `f` of its values; planes in parallel.
fn per_plane<T: Send>(x: &[f32], hw: usize, f: impl Fn(usize, &[f32]) -> T + Sync) -> Vec<T> {
    x.par_chunks(hw).enumerate().map(|(p, v)| f(p, v)).collect()
}

/// Each channel's sum of its planes' shares, added in plane order.
fn channel_sums(shares: &[f64], c: usize) -> Vec<f64> {
    let mut sums = vec![0.0f64; c];
    for (plane, share) in shares.iter().enumerate() {
        sums[plane % c] += share;
    }
    sums
}

/// Per channel, the mean and biased variance over batch and pixels.
fn statistics(x: &[f32], [b, c, hw]: [usize; 3]) -> (Vec<f32>, Vec<f32>) {
    let n = (b * hw) as f64;
    let means = |shares: &[f64]| -> Vec<f32> {
        channel_sums(shares, c)
            .iter()
            .map(|s| (s / n) as f32)
            .collect()
    };
    let mean = means(&per_plane(x, hw, |_, v| lane_sum(hw, |i| v[i])));
    let var = means(&per_plane(x, hw, |p, v| {
        let m = mean[p % c];
        lane_sum(hw, |i| (v[i] - m) * (v[i] - m))
    }));
    (mean, var)
}

/// Per channel, the factor and offset of `x`: `(x - mean) / sqrt(var + eps) gamma + beta`.
fn affine(gamma: &[f32], beta: &[f32], mean: &[f32], var: &[f32], eps: f64) -> Vec<(f32, f32)> {
    (0..gamma.len())
        .map(|ch| {
            let scale = gamma[ch] / (var[ch] + eps as f32).sqrt();
            (scale, beta[ch] - mean[ch] * scale)
        })
        .collect()
}

fn normalise(x: &[f32], [_, c, hw]: [usize; 3], affine: &[(f32, f32)]) -> Vec<f32> {
    let mut y = vec![0.0f32; x.len()];
    y.par_chunks_mut(hw)
        .zip(x.par_chunks(hw))
        .enumerate()
        .for_each(|(plane, (out, values))| {
            let (scale, offset) = affine[plane % c];
            for (o, &v) in out.iter_mut().zip(values) {
                *o = v * scale + offset;
            }
        });
    y
}

/// dx, dgamma and dbeta from the output gradient `g` (burn's formulas).
fn backward(
    x: &[f32],
    g: &[f32],
    [b, c, hw]: [usize; 3],
    gamma: &[f32],
    (mean, var): (&[f32], &[f32]),
    eps: f64,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let n = (b * hw) as f64;
    let inv_std: Vec<f32> = var.iter().map(|v| 1.0 / (v + eps as f32).sqrt()).collect();
    let g_sums = per_plane(g, hw, |_, d| lane_sum(hw, |i| d[i]));
    let gx_sums = per_plane(g, hw, |p, d| {
        let (v, ch) = (&x[p * hw..][..hw], p % c);
        lane_sum(hw, |i| d[i] * (v[i] - mean[ch])) * inv_std[ch] as f64
    });
    // dbeta and dgamma, the sums of g and of g x-hat; the input gradient takes their means.
    let (dbeta, dgamma) = (channel_sums(&g_sums, c), channel_sums(&gx_sums, c));
    let mut dx = vec![0.0f32; x.len()];
    dx.par_chunks_mut(hw).enumerate().for_each(|(p, out)| {
        let ch = p % c;
        let (v, d) = (&x[p * hw..][..hw], &g[p * hw..][..hw]);
        let (mg, mgx) = ((dbeta[ch] / n) as f32, (dgamma[ch] / n) as f32);
        let (m, inv) = (mean[ch], inv_std[ch]);
        let scale = gamma[ch] * inv;
        for i in 0..hw {
            out[i] = scale * ((d[i] - mg) - (v[i] - m) * inv * mgx);
        }
    });
    let to_f32 = |sums: Vec<f64>| sums.into_iter().map(|s| s as f32).collect();
    (dx, to_f32(dgamma), to_f32(dbeta))
}

impl NormKernels for Flex {
    fn batch_norm_train(
        x: FlexTensor,
        gamma: FlexTensor,
        beta: FlexTensor,
        epsilon: f64,
    ) -> (FlexTensor, FlexTensor, FlexTensor) {
        let shape = planes(&dims(&x));
        let x = floats(&x);
        let (mean, var) = statistics(&x, shape);
        let affine = affine(&floats(&gamma), &floats(&beta), &mean, &var, epsilon);
        let y = flex_tensor(normalise(&x, shape, &affine), dims(&x.0));
        let c = shape[1];
        (y, flex_tensor(mean, [c]), flex_tensor(var, [c]))
    }

    fn batch_norm(
        x: FlexTensor,
        gamma: FlexTensor,
        beta: FlexTensor,
        mean: FlexTensor,
        variance: FlexTensor,
        epsilon: f64,
    ) -> FlexTensor {
        let shape = planes(&dims(&x));
        let (mean, var) = (floats(&mean), floats(&variance));
        let affine = affine(&floats(&gamma), &floats(&beta), &mean, &var, epsilon);
        flex_tensor(normalise(&floats(&x), shape, &affine), dims(&x))
    }
}

impl<C: CheckpointStrategy> NormKernels for Autodiff<Flex, C> {
    fn batch_norm_train(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        /// Keeps the input, gamma and the batch statistics.
        #[derive(Debug)]
        struct NormBackward;

        impl Backward<Flex, 3> for NormBackward {
            type State = (FlexTensor, FlexTensor, FlexTensor, FlexTensor, f64);

            fn backward(
                self,
                ops: Ops<Self::State, 3>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let [node_x, node_gamma, node_beta] = ops.parents;
                let grad = grads.consume::<Flex>(&ops.node);
                let (x, gamma, mean, var, epsilon) = ops.state;
                let shape = planes(&dims(&x));
                let statistics = (&*floats(&mean), &*floats(&var));
                let (dx, dgamma, dbeta) = backward(
                    &floats(&x),
                    &floats(&grad),
                    shape,
                    &floats(&gamma),
                    statistics,
                    epsilon,
                );
                if let Some(node) = node_x {
                    grads.register::<Flex>(node.id, flex_tensor(dx, dims(&x)));
                }
                if let Some(node) = node_gamma {
                    grads.register::<Flex>(node.id, flex_tensor(dgamma, [shape[1]]));
                }
                if let Some(node) = node_beta {
                    grads.register::<Flex>(node.id, flex_tensor(dbeta, [shape[1]]));
                }
            }
        }

        let nodes = [x.node(), gamma.node(), beta.node()];
        let (x, gamma, beta) = (
            x.into_primitive(),
            gamma.into_primitive(),
            beta.into_primitive(),
        );
        let (y, mean, var) = Flex::batch_norm_train(x.clone(), gamma.clone(), beta, epsilon);
        let statistics = (
            Self::from_inner(mean.clone()),
            Self::from_inner(var.clone()),
        );
        let y = match NormBackward.prepare::<C>(nodes).compute_bound().stateful() {
            OpsKind::Tracked(prep) => prep.finish((x, gamma, mean, var, epsilon), y),
            OpsKind::UnTracked(prep) => prep.finish(y),
        };
        (y, statistics.0, statistics.1)
    }

    fn batch_norm(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        mean: FloatTensor<Self>,
        variance: FloatTensor<Self>,
        epsilon: f64,
    ) -> FloatTensor<Self> {
        // Burn's own composition, differentiable in x, gamma and beta (the wrapper sends
        // only the plain device's inference here).
        <Self as burn::backend::ops::ModuleOps<Self>>::batch_norm(
            x, gamma, beta, mean, variance, epsilon,
        )
    }
}

#[cfg(test)]
mod tests {
    use burn::module::Module;
    use burn::nn::BatchNormConfig;
    use burn::tensor::Device;

    use super::*;
    use crate::agent::kernels::{assert_near, on_threads, random};
    use crate::agent::test_support::values;

    /// Two training steps' outputs and input, gamma and beta gradients, then an inference
    /// output from the running statistics they left.
    fn run(dims: [usize; 4], norm_of: fn(&BatchNorm, Tensor<4>) -> Tensor<4>) -> Vec<Vec<f32>> {
        let device = Device::flex().autodiff();
        let mut norm = BatchNormConfig::new(dims[1]).init(&device);
        let parameter = |seed, offset: f32| -> Tensor<1> {
            (random([dims[1]], seed, &device) + offset).require_grad()
        };
        norm.gamma = norm.gamma.clone().map(|_| parameter(5, 1.0));
        norm.beta = norm.beta.clone().map(|_| parameter(6, 0.0));
        let mut parts = Vec::new();
        for step in 0..2 {
            let x = (random(dims, 7 + step, &device) * 3.0 + 1.0).require_grad();
            let y = norm_of(&norm, x.clone());
            let weighting = random(dims, 9 + step, &device);
            let grads = (y.clone() * weighting).sum().backward();
            parts.push(values(y.inner()));
            parts.push(values(x.grad(&grads).expect("dx")));
            parts.push(values(norm.gamma.val().grad(&grads).expect("dgamma")));
            parts.push(values(norm.beta.val().grad(&grads).expect("dbeta")));
        }
        let valid = norm.valid();
        parts.push(values(norm_of(&valid, random(dims, 13, &Device::flex()))));
        parts
    }

    #[test]
    fn forward_gradients_and_running_statistics_equal_burns_batch_norm() {
        for dims in [[4, 3, 5, 7], [2, 8, 21, 21], [3, 1, 2, 2], [1, 2, 3, 3]] {
            let expected = run(dims, |n, x| n.forward(x));
            let got = run(dims, batch_norm);
            for (part, (e, g)) in expected.iter().zip(&got).enumerate() {
                assert_near(e, g, &format!("{dims:?} part {part}"));
            }
        }
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let on = |threads| on_threads(threads, || run([5, 3, 9, 9], batch_norm));
        let one = on(1);
        assert_eq!(one, on(2));
        assert_eq!(one, on(3));
    }
}
