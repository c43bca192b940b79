//! Max-pooling over non-overlapping k x k windows (stride k, no padding, the last
//! incomplete row and column of windows dropped), as burn's `MaxPool2d` with its default
//! stride. Flex's own goes through its 3-d pool with 64-bit indices and parallel tasks,
//! which at these sizes took 9-15% of a training step (docs/results.md).

use burn::backend::autodiff::Autodiff;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, backend_extension};
use burn::nn::pool::MaxPool2dConfig;
use burn::tensor::Tensor;

use super::{dims, flex_tensor, floats, on_flex};

#[backend_extension(Flex, Autodiff)]
pub trait PoolKernels: Backend {
    /// `[B, C, H, W]` to `[B, C, H / k, W / k]`, each value the largest of its window.
    fn max_pool(x: FloatTensor<Self>, kernel: usize) -> FloatTensor<Self>;
}

/// `x` max-pooled over k x k windows with stride k.
pub(crate) fn max_pool(x: Tensor<4>, kernel: usize) -> Tensor<4> {
    if on_flex(&x) {
        let y = <burn::backend::Dispatch as PoolKernels>::max_pool(x.into_dispatch(), kernel);
        return Tensor::from_dispatch(y);
    }
    MaxPool2dConfig::new([kernel; 2]).init().forward(x)
}

/// The pooled values.
fn pooled(x: &[f32], [b, c, h, w]: [usize; 4], k: usize) -> Vec<f32> {
    let (oh, ow) = (h / k, w / k);
    let mut values = vec![f32::NEG_INFINITY; b * c * oh * ow];
    if values.is_empty() {
        return values;
    }
    for (plane, out) in values.chunks_mut(oh * ow).enumerate() {
        let image = &x[plane * h * w..][..h * w];
        for (oy, row) in out.chunks_mut(ow).enumerate() {
            for y in oy * k..oy * k + k {
                let line = &image[y * w..][..ow * k];
                for (o, window) in row.iter_mut().zip(line.chunks_exact(k)) {
                    *o = window.iter().fold(*o, |m, &v| m.max(v));
                }
            }
        }
    }
    values
}

/// For each pooled value, the index in `x` it came from: the first largest in row-major
/// order within its window, as burn's pool picks on ties.
fn sources(x: &[f32], [b, c, h, w]: [usize; 4], k: usize) -> Vec<u32> {
    let (oh, ow) = (h / k, w / k);
    let mut from = Vec::with_capacity(b * c * oh * ow);
    for plane in 0..b * c {
        let base = plane * h * w;
        for oy in 0..oh {
            for ox in 0..ow {
                let mut best = base + oy * k * w + ox * k;
                for y in oy * k..oy * k + k {
                    let start = base + y * w + ox * k;
                    for i in start..start + k {
                        if x[i] > x[best] {
                            best = i;
                        }
                    }
                }
                from.push(best as u32);
            }
        }
    }
    from
}

fn shape(x: &FlexTensor, kernel: usize) -> [usize; 4] {
    let dims: [usize; 4] = dims(x).try_into().expect("max_pool takes 4-d tensors");
    assert!(kernel > 0, "a pool kernel of at least 1");
    dims
}

impl PoolKernels for Flex {
    fn max_pool(x: FlexTensor, kernel: usize) -> FlexTensor {
        let [b, c, h, w] = shape(&x, kernel);
        let values = pooled(&floats(&x), [b, c, h, w], kernel);
        flex_tensor(values, [b, c, h / kernel, w / kernel])
    }
}

impl<C: CheckpointStrategy> PoolKernels for Autodiff<Flex, C> {
    fn max_pool(x: FloatTensor<Self>, kernel: usize) -> FloatTensor<Self> {
        /// Keeps where each output came from and the input's shape.
        #[derive(Debug)]
        struct PoolBackward;

        impl Backward<Flex, 1> for PoolBackward {
            type State = (Vec<u32>, Vec<usize>);

            fn backward(
                self,
                ops: Ops<Self::State, 1>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let [parent] = ops.parents;
                let grad = grads.consume::<Flex>(&ops.node);
                let Some(node) = parent else { return };
                let (from, input) = ops.state;
                // Windows do not overlap: each input value has at most one output's gradient.
                let mut dx = vec![0.0f32; input.iter().product()];
                for (&i, &g) in from.iter().zip(floats(&grad).iter()) {
                    dx[i as usize] = g;
                }
                grads.register::<Flex>(node.id, flex_tensor(dx, input));
            }
        }

        let node = x.node();
        let x = x.into_primitive();
        let dims = shape(&x, kernel);
        let y = Flex::max_pool(x.clone(), kernel);
        match PoolBackward.prepare::<C>([node]).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let from = sources(&floats(&x), dims, kernel);
                prep.finish((from, dims.to_vec()), y)
            }
            OpsKind::UnTracked(prep) => prep.finish(y),
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::Device;

    use super::*;
    use crate::agent::kernels::random;
    use crate::agent::test_support::values;

    /// The output and the input gradient of a random weighting of it.
    fn run(dims: [usize; 4], k: usize, pool: fn(Tensor<4>, usize) -> Tensor<4>) -> [Vec<f32>; 2] {
        let device = Device::flex().autodiff();
        let mut x = random(dims, 11, &device);
        // Ties, as a ReLU before a BatchNorm makes them: every negative value one value.
        x = x.clamp_min(0.0).require_grad();
        let y = pool(x.clone(), k);
        let weighting = random(y.dims(), 12, &device);
        let grads = (y.clone() * weighting).sum().backward();
        [
            values(y.inner()),
            values(x.grad(&grads).expect("a gradient")),
        ]
    }

    fn burns(x: Tensor<4>, k: usize) -> Tensor<4> {
        MaxPool2dConfig::new([k, k]).init().forward(x)
    }

    #[test]
    fn forward_and_gradient_equal_burns_pool() {
        // Sizes divisible by k and not, the presets' kernels (2, 3) and 1.
        for (dims, k) in [
            ([2, 3, 6, 6], 2),
            ([3, 2, 7, 5], 2),
            ([2, 4, 21, 21], 3),
            ([1, 2, 8, 10], 3),
            ([2, 2, 3, 3], 1),
        ] {
            assert_eq!(
                run(dims, k, max_pool),
                run(dims, k, burns),
                "{dims:?} k {k}"
            );
        }
    }
}
