//! The network's CPU kernels: burn backend extensions (`#[backend_extension]`) for Flex
//! and Autodiff, each with a forward and a backward of its own, where burn's generic ops
//! spend most of their time on overhead at this crate's sizes (docs/results.md,
//! "Training speed"). Every sum runs in a fixed order, so results do not depend on the
//! thread count. Other devices (wgpu) keep burn's own ops: each wrapper picks.
//!
//! - [`conv`]: "same" convolutions (+ bias, + ReLU).
//! - [`norm`]: batch normalisation, training and inference.
//! - [`pool`]: max-pooling over non-overlapping windows.
//! - [`gradient`]: the identity that scales its gradient.

pub mod conv;
pub mod gradient;
pub mod norm;
pub mod pool;

use burn::backend::flex::FlexTensor;
use burn::tensor::{Device, Tensor, TensorData};

/// Whether `x` lives on the CPU device these kernels serve (autodiff or not).
fn on_flex<const D: usize>(x: &Tensor<D>) -> bool {
    x.device().inner() == Device::flex()
}

/// A tensor's values in row-major order, copied only if they are not already.
struct Floats(FlexTensor);

impl std::ops::Deref for Floats {
    type Target = [f32];

    fn deref(&self) -> &[f32] {
        self.0.as_slice().expect("contiguous f32 values")
    }
}

fn floats(tensor: &FlexTensor) -> Floats {
    Floats(tensor.to_contiguous())
}

fn flex_tensor(values: Vec<f32>, shape: impl Into<burn::tensor::Shape>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

fn dims(tensor: &FlexTensor) -> Vec<usize> {
    use burn::backend::TensorMetadata;
    tensor.shape().to_vec()
}

/// A tensor of values uniform in -1..1 from a generator of its own (burn's may be
/// shared by tests running at once).
#[cfg(test)]
fn random<const D: usize>(shape: [usize; D], seed: u64, device: &Device) -> Tensor<D> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let n = shape.iter().product();
    let values: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// Asserts `got` equals burn's `expected` to 1e-5 of the part's largest value: sums of
/// hundreds of terms differ in their last bits with the order of summation.
#[cfg(test)]
fn assert_near(expected: &[f32], got: &[f32], what: &str) {
    assert_eq!(expected.len(), got.len(), "{what}: lengths");
    let scale = expected.iter().fold(1.0f32, |m, v| m.max(v.abs()));
    for (i, (a, b)) in expected.iter().zip(got).enumerate() {
        assert!(
            (a - b).abs() <= 1e-5 * scale,
            "{what}[{i}]: {b} against burn's {a} (scale {scale})"
        );
    }
}

/// `work` on a thread pool of `threads` threads.
#[cfg(test)]
fn on_threads<T: Send>(threads: usize, work: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool");
    pool.install(work)
}
