//! "Same" convolutions (stride 1, odd square kernels, bias, optionally ReLU) on burn
//! Flex, forward and backward. Flex has no convolution backward of its own: burn's
//! generic one builds per-pixel buffers and runs far below the machine's matrix speed at
//! the sizes these networks use. Here each image is one im2col and one `gemm` product per
//! pass, images in parallel, buffers reused per thread.

use std::cell::RefCell;

use burn::backend::autodiff::Autodiff;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, backend_extension};
use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::tensor::Tensor;
use burn::tensor::activation::relu;

use rayon::prelude::*;

use super::{dims, flex_tensor, floats, on_flex};

/// Convolutions this crate computes itself on CPU backends.
#[backend_extension(Flex, Autodiff)]
pub trait ConvKernels: Backend {
    /// `[B, C, H, W]` through `[F, C, K, K]` weights and `[F]` biases, stride 1, padded by
    /// K / 2: `[B, F, H, W]`, through a ReLU when `apply_relu`.
    fn conv_same(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        apply_relu: bool,
    ) -> FloatTensor<Self>;
}

/// `conv`'s output on `x` (a "same" convolution with bias), through a ReLU when
/// `apply_relu`:
/// this module's kernels on the CPU, burn's convolution elsewhere.
pub(crate) fn conv_same(conv: &Conv2d, x: Tensor<4>, apply_relu: bool) -> Tensor<4> {
    let bias = conv.bias.as_ref().map(|b| b.val());
    let supported = conv.stride == [1, 1]
        && conv.padding == PaddingConfig2d::Same
        && conv.dilation == [1, 1]
        && conv.groups == 1
        && conv.kernel_size[0] == conv.kernel_size[1]
        && conv.kernel_size[0] % 2 == 1;
    match bias {
        Some(bias) if supported && on_flex(&x) => {
            let y = <burn::backend::Dispatch as ConvKernels>::conv_same(
                x.into_dispatch(),
                conv.weight.val().into_dispatch(),
                bias.into_dispatch(),
                apply_relu,
            );
            Tensor::from_dispatch(y)
        }
        _ if apply_relu => relu(conv.forward(x)),
        _ => conv.forward(x),
    }
}

/// The sizes of one convolution.
#[derive(Debug, Clone, Copy)]
struct Shape {
    batch: usize,
    channels: usize,
    height: usize,
    width: usize,
    filters: usize,
    kernel: usize,
}

impl Shape {
    fn of(x: &[usize], weight: &[usize]) -> Self {
        assert!(
            x.len() == 4 && weight.len() == 4,
            "conv_same takes 4-d tensors"
        );
        assert_eq!(x[1], weight[1], "input channels and weights disagree");
        assert!(
            weight[2] == weight[3] && weight[2] % 2 == 1,
            "conv_same takes odd square kernels"
        );
        Self {
            batch: x[0],
            channels: x[1],
            height: x[2],
            width: x[3],
            filters: weight[0],
            kernel: weight[2],
        }
    }

    fn pixels(&self) -> usize {
        self.height * self.width
    }

    /// Rows of an image's im2col matrix: C K K.
    fn taps(&self) -> usize {
        self.channels * self.kernel * self.kernel
    }

    fn image(&self) -> usize {
        self.channels * self.pixels()
    }

    fn output(&self) -> usize {
        self.filters * self.pixels()
    }

    /// For each tap (c, ky, kx) and output row, the input row it reads and the output
    /// columns lo..hi whose input column (ox + kx - K/2) lies inside the image.
    fn for_each_tap_row(&self, mut visit: impl FnMut(usize, usize, usize, usize, usize, usize)) {
        let (h, w, k) = (self.height, self.width, self.kernel);
        let pad = k / 2;
        for c in 0..self.channels {
            for ky in 0..k {
                for kx in 0..k {
                    let tap = (c * k + ky) * k + kx;
                    let lo = pad.saturating_sub(kx);
                    let hi = (w + pad).saturating_sub(kx).min(w);
                    for oy in 0..h {
                        let iy = oy + ky;
                        if iy < pad || iy - pad >= h || lo >= hi {
                            continue;
                        }
                        // Input column of output column lo: lo + kx - pad.
                        visit(tap, c, iy - pad, oy, lo, hi);
                    }
                }
            }
        }
    }

    /// cols `[C K K, H W]` of one image `[C, H, W]`, zero where the kernel overhangs.
    /// A tap's row is its channel shifted by (ky - K/2) rows and (kx - K/2) columns: one
    /// copy of the whole shifted span (a copy per image row would be thousands of short
    /// `memcpy` calls), then the columns that wrapped across a row's end set to zero.
    fn im2col(&self, image: &[f32], cols: &mut [f32]) {
        let (h, w, k) = (self.height, self.width, self.kernel);
        let (hw, pad) = (h * w, k / 2);
        for (tap, out) in cols.chunks_mut(hw).enumerate() {
            let (c, ky, kx) = (tap / (k * k), tap / k % k, tap % k);
            // Output rows oy_lo..oy_hi read image rows; columns lo..hi read image columns.
            let oy_lo = pad.saturating_sub(ky).min(h);
            let oy_hi = (h + pad).saturating_sub(ky).min(h).max(oy_lo);
            let lo = pad.saturating_sub(kx).min(w);
            let hi = (w + pad).saturating_sub(kx).min(w).max(lo);
            if lo == hi || oy_lo == oy_hi {
                out.fill(0.0);
                continue;
            }
            out[..oy_lo * w].fill(0.0);
            out[oy_hi * w..].fill(0.0);
            let plane = &image[c * hw..][..hw];
            let shift = (ky * w + kx) as isize - (pad * w + pad) as isize;
            // Clipped to the plane; what the clip leaves out lies in the zeroed columns.
            let start = (oy_lo * w).max((-shift).max(0) as usize);
            let end = (oy_hi * w).min((hw as isize - shift) as usize);
            let from = (start as isize + shift) as usize;
            out[start..end].copy_from_slice(&plane[from..from + end - start]);
            // Column by column: a few strided stores, not two short fills per row.
            for column in (0..lo).chain(hi..w) {
                for oy in oy_lo..oy_hi {
                    out[oy * w + column] = 0.0;
                }
            }
        }
    }

    /// Adds cols `[C K K, H W]` back onto one image's gradient `[C, H, W]`.
    fn col2im_add(&self, cols: &[f32], image: &mut [f32]) {
        let (hw, w, pad) = (self.pixels(), self.width, self.kernel / 2);
        self.for_each_tap_row(|tap, c, iy, oy, lo, hi| {
            let kx = tap % self.kernel;
            let dst = c * hw + iy * w + lo + kx - pad;
            let src = tap * hw + oy * w;
            for (d, s) in image[dst..dst + hi - lo]
                .iter_mut()
                .zip(&cols[src + lo..src + hi])
            {
                *d += *s;
            }
        });
    }
}

thread_local! {
    /// One image's im2col matrix, kept between calls.
    static COLUMNS: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Runs `work` with this thread's column buffer at `len` floats.
fn with_columns<T>(len: usize, work: impl FnOnce(&mut [f32]) -> T) -> T {
    COLUMNS.with(|cell| {
        let mut buffer = cell.borrow_mut();
        if buffer.len() < len {
            buffer.resize(len, 0.0);
        }
        work(&mut buffer[..len])
    })
}

/// dst `[m, n]` (row-major, `dst_rs` apart) = lhs `[m, k]` x rhs `[k, n]`, each operand
/// given by its column and row strides; added to dst when `accumulate`.
#[allow(clippy::too_many_arguments)]
fn matmul(
    (m, n, k): (usize, usize, usize),
    dst: &mut [f32],
    accumulate: bool,
    lhs: (&[f32], isize, isize),
    rhs: (&[f32], isize, isize),
) {
    assert!(dst.len() >= m * n);
    // SAFETY: the slices hold the m x k, k x n and m x n elements their strides reach
    // (callers pass whole row-major matrices or their transposes).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            lhs.0.as_ptr(),
            lhs.1,
            lhs.2,
            rhs.0.as_ptr(),
            rhs.1,
            rhs.2,
            if accumulate { 1.0 } else { 0.0 },
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

fn forward(shape: Shape, x: &[f32], weight: &[f32], bias: &[f32], apply_relu: bool) -> Vec<f32> {
    let (taps, hw) = (shape.taps(), shape.pixels());
    let mut out = vec![0.0f32; shape.batch * shape.output()];
    out.par_chunks_mut(shape.output())
        .zip(x.par_chunks(shape.image()))
        .for_each(|(out, image)| {
            with_columns(taps * hw, |cols| {
                shape.im2col(image, cols);
                let (w, c) = ((weight, 1, taps as isize), (&*cols, 1, hw as isize));
                matmul((shape.filters, hw, taps), out, false, w, c);
            });
            for (row, &b) in out.chunks_mut(hw).zip(bias) {
                for v in row {
                    *v += b;
                    if apply_relu && *v < 0.0 {
                        *v = 0.0;
                    }
                }
            }
        });
    out
}

/// One image's share of the weight gradient (dw `[F, C K K]` = g `[F, H W]` x cols^T),
/// and its input gradient into `dx` (cols' gradient w^T x g, summed back onto the image).
fn image_backward(
    shape: Shape,
    image: &[f32],
    weight: &[f32],
    g: &[f32],
    dx: Option<&mut [f32]>,
) -> Vec<f32> {
    let (taps, hw, filters) = (shape.taps(), shape.pixels(), shape.filters);
    with_columns(taps * hw, |cols| {
        shape.im2col(image, cols);
        let mut dw = vec![0.0f32; filters * taps];
        let (g_rows, cols_t) = ((g, 1, hw as isize), (&*cols, hw as isize, 1));
        matmul((filters, taps, hw), &mut dw, false, g_rows, cols_t);
        if let Some(dx) = dx {
            let (w_t, g_rows) = ((weight, taps as isize, 1), (g, 1, hw as isize));
            matmul((taps, hw, filters), cols, false, w_t, g_rows);
            shape.col2im_add(cols, dx);
        }
        dw
    })
}

/// dx (when `input`), dw and db from the output gradient `grad`.
fn backward(
    shape: Shape,
    x: &[f32],
    weight: &[f32],
    grad: &[f32],
    input: bool,
) -> (Option<Vec<f32>>, Vec<f32>, Vec<f32>) {
    let (hw, filters) = (shape.pixels(), shape.filters);
    let images = x
        .par_chunks(shape.image())
        .zip(grad.par_chunks(shape.output()));
    let (dx, shares): (Option<Vec<f32>>, Vec<Vec<f32>>) = if input {
        let mut dx = vec![0.0f32; x.len()];
        let shares = dx
            .par_chunks_mut(shape.image())
            .zip(images)
            .map(|(dx, (image, g))| image_backward(shape, image, weight, g, Some(dx)))
            .collect();
        (Some(dx), shares)
    } else {
        let shares = images
            .map(|(image, g)| image_backward(shape, image, weight, g, None))
            .collect();
        (None, shares)
    };
    // Summed in image order, whatever the threads did.
    let mut dw = vec![0.0f32; filters * shape.taps()];
    for share in shares {
        dw.iter_mut().zip(&share).for_each(|(a, b)| *a += b);
    }
    let mut db = vec![0.0f32; filters];
    for g in grad.chunks(shape.output()) {
        for (d, row) in db.iter_mut().zip(g.chunks(hw)) {
            *d += row.iter().sum::<f32>();
        }
    }
    (dx, dw, db)
}

impl ConvKernels for Flex {
    fn conv_same(
        x: FlexTensor,
        weight: FlexTensor,
        bias: FlexTensor,
        apply_relu: bool,
    ) -> FlexTensor {
        let shape = Shape::of(&dims(&x), &dims(&weight));
        let out = forward(
            shape,
            &floats(&x),
            &floats(&weight),
            &floats(&bias),
            apply_relu,
        );
        let [b, f, h, w] = [shape.batch, shape.filters, shape.height, shape.width];
        flex_tensor(out, [b, f, h, w])
    }
}

impl<C: CheckpointStrategy> ConvKernels for Autodiff<Flex, C> {
    fn conv_same(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        apply_relu: bool,
    ) -> FloatTensor<Self> {
        /// Keeps the input, the weights and (for the ReLU's mask) the output.
        #[derive(Debug)]
        struct ConvBackward;

        impl Backward<Flex, 3> for ConvBackward {
            type State = (FlexTensor, FlexTensor, FlexTensor, bool);

            fn backward(
                self,
                ops: Ops<Self::State, 3>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let [node_x, node_weight, node_bias] = ops.parents;
                let grad = grads.consume::<Flex>(&ops.node);
                let (x, weight, output, apply_relu) = ops.state;
                let shape = Shape::of(&dims(&x), &dims(&weight));
                let mut grad = floats(&grad).to_vec();
                if apply_relu {
                    for (g, &y) in grad.iter_mut().zip(floats(&output).iter()) {
                        if y <= 0.0 {
                            *g = 0.0;
                        }
                    }
                }
                let input = node_x.is_some();
                let (dx, dw, db) = backward(shape, &floats(&x), &floats(&weight), &grad, input);
                if let (Some(node), Some(dx)) = (node_x, dx) {
                    grads.register::<Flex>(node.id, flex_tensor(dx, dims(&x)));
                }
                if let Some(node) = node_weight {
                    grads.register::<Flex>(node.id, flex_tensor(dw, dims(&weight)));
                }
                if let Some(node) = node_bias {
                    grads.register::<Flex>(node.id, flex_tensor(db, [shape.filters]));
                }
            }
        }

        let nodes = [x.node(), weight.node(), bias.node()];
        let (x, weight, bias) = (
            x.into_primitive(),
            weight.into_primitive(),
            bias.into_primitive(),
        );
        match ConvBackward.prepare::<C>(nodes).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let output = Flex::conv_same(x.clone(), weight.clone(), bias, apply_relu);
                prep.finish((x, weight, output.clone(), apply_relu), output)
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::conv_same(x, weight, bias, apply_relu)),
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::module::conv2d;
    use burn::tensor::ops::ConvOptions;
    use burn::tensor::{Device, Tensor};

    use super::*;
    use crate::agent::kernels::{assert_near, on_threads, random};
    use crate::agent::test_support::values;

    /// `(x, w, b)`, tracked by autodiff.
    fn operands(shape: Shape, seed: u64) -> [Tensor<4>; 3] {
        let device = Device::flex().autodiff();
        let Shape {
            batch: b,
            channels: c,
            height: h,
            width: w,
            filters: f,
            kernel: k,
        } = shape;
        [
            random([b, c, h, w], seed, &device),
            random([f, c, k, k], seed + 1, &device),
            random([1, 1, 1, f], seed + 2, &device),
        ]
        .map(|t| t.require_grad())
    }

    fn ours(x: Tensor<4>, w: Tensor<4>, b: Tensor<1>, apply_relu: bool) -> Tensor<4> {
        Tensor::from_dispatch(<burn::backend::Dispatch as ConvKernels>::conv_same(
            x.into_dispatch(),
            w.into_dispatch(),
            b.into_dispatch(),
            apply_relu,
        ))
    }

    fn burns(x: Tensor<4>, w: Tensor<4>, b: Tensor<1>, apply_relu: bool) -> Tensor<4> {
        let [.., k, _] = w.dims();
        let options = ConvOptions::new([1, 1], [k / 2, k / 2], [1, 1], 1);
        let y = conv2d(x, w, Some(b), options);
        if apply_relu { relu(y) } else { y }
    }

    /// The output, then the gradients of x, w and b of a random weighting of it.
    fn run(
        shape: Shape,
        apply_relu: bool,
        conv: fn(Tensor<4>, Tensor<4>, Tensor<1>, bool) -> Tensor<4>,
    ) -> [Vec<f32>; 4] {
        let [x, w, b] = operands(shape, 7);
        let bias = b.clone().flatten::<1>(0, 3);
        let y = conv(x.clone(), w.clone(), bias, apply_relu);
        let weighting = random(y.dims(), 8, &y.device());
        let grads = (y.clone() * weighting).sum().backward();
        let grad = |t: &Tensor<4>| values(t.grad(&grads).expect("a gradient"));
        [values(y.inner()), grad(&x), grad(&w), grad(&b)]
    }

    const SHAPES: [(usize, usize, usize, usize, usize, usize); 7] = [
        // batch, channels, height, width, filters, kernel: odd and uneven sizes, every
        // kernel the presets use (1, 3, 5, 7), kernels wider than the image.
        (2, 3, 5, 7, 4, 3),
        (3, 2, 9, 6, 5, 5),
        (1, 4, 8, 8, 3, 1),
        (2, 6, 11, 11, 8, 7),
        (4, 5, 3, 4, 2, 7),
        (2, 3, 2, 2, 3, 7),
        (2, 16, 21, 21, 16, 3),
    ];

    fn shape(
        (batch, channels, height, width, filters, kernel): (
            usize,
            usize,
            usize,
            usize,
            usize,
            usize,
        ),
    ) -> Shape {
        Shape {
            batch,
            channels,
            height,
            width,
            filters,
            kernel,
        }
    }

    #[test]
    fn forward_and_gradients_equal_burns_convolution() {
        for dims in SHAPES {
            for apply_relu in [false, true] {
                let expected = run(shape(dims), apply_relu, burns);
                let got = run(shape(dims), apply_relu, ours);
                for (part, (e, g)) in ["y", "dx", "dw", "db"]
                    .iter()
                    .zip(expected.iter().zip(&got))
                {
                    assert_near(e, g, &format!("{dims:?} relu {apply_relu}: {part}"));
                }
            }
        }
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let dims = shape((6, 5, 9, 9, 4, 3));
        let on = |threads| on_threads(threads, || run(dims, true, ours));
        let one = on(1);
        assert_eq!(one, on(2));
        assert_eq!(one, on(3));
    }
}
