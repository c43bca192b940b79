//! The identity whose backward scales the gradient, where the network's branches split.
//! Composed of burn's ops (`x s + detach(x) (1 - s)`) it costs two multiplications and
//! an addition over the whole trunk output in every forward pass, the acting and target
//! passes included, and three more passes back; here it costs nothing forward and one
//! multiplication back.

use burn::backend::autodiff::Autodiff;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, backend_extension};
use burn::tensor::Tensor;

use super::on_flex;

#[backend_extension(Flex, Autodiff)]
pub trait GradientKernels: Backend {
    /// `x` unchanged; its gradient multiplied by `scale` on the way back.
    fn scale_gradient(x: FloatTensor<Self>, scale: f32) -> FloatTensor<Self>;
}

/// Passes `x` forward unchanged and scales its gradient by `scale` on the way back.
pub(crate) fn scale_gradient<const D: usize>(x: Tensor<D>, scale: f32) -> Tensor<D> {
    if on_flex(&x) {
        let y =
            <burn::backend::Dispatch as GradientKernels>::scale_gradient(x.into_dispatch(), scale);
        return Tensor::from_dispatch(y);
    }
    x.clone() * scale + x.detach() * (1.0 - scale)
}

impl GradientKernels for Flex {
    fn scale_gradient(x: FlexTensor, _scale: f32) -> FlexTensor {
        x
    }
}

impl<C: CheckpointStrategy> GradientKernels for Autodiff<Flex, C> {
    fn scale_gradient(x: FloatTensor<Self>, scale: f32) -> FloatTensor<Self> {
        #[derive(Debug)]
        struct ScaleBackward;

        impl Backward<Flex, 1> for ScaleBackward {
            type State = f32;

            fn backward(
                self,
                ops: Ops<Self::State, 1>,
                grads: &mut Gradients,
                _checkpointer: &mut Checkpointer,
            ) {
                let [parent] = ops.parents;
                let grad = grads.consume::<Flex>(&ops.node);
                if let Some(node) = parent {
                    let scaled = Flex::float_mul_scalar(grad, ops.state.into());
                    grads.register::<Flex>(node.id, scaled);
                }
            }
        }

        let node = x.node();
        let x = x.into_primitive();
        match ScaleBackward
            .prepare::<C>([node])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish(scale, x),
            OpsKind::UnTracked(prep) => prep.finish(x),
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::Device;

    use super::*;
    use crate::agent::kernels::random;
    use crate::agent::test_support::values;

    #[test]
    fn values_pass_unchanged_and_gradients_are_scaled() {
        for device in [Device::flex(), Device::flex().autodiff()] {
            let x = random([2, 3, 4, 5], 3, &device);
            assert_eq!(values(scale_gradient(x.clone(), 0.3)), values(x));
        }
        let device = Device::flex().autodiff();
        let x = random([2, 3, 4, 5], 3, &device).require_grad();
        let weighting = random([2, 3, 4, 5], 4, &device);
        // Through a product before and after, so the scaled gradient has to travel on.
        let y = scale_gradient(x.clone() * 2.0, 0.25) * weighting.clone();
        let grads = y.sum().backward();
        let expected: Vec<f32> = values(weighting).iter().map(|w| w * 0.5).collect();
        let got = values(x.grad(&grads).expect("a gradient"));
        for (e, g) in expected.iter().zip(&got) {
            assert!((e - g).abs() <= 1e-6, "{g} against {e}");
        }
    }
}
