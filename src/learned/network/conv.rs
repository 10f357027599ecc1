//! A hand-written convolution of one observation for the recommender's
//! batch-1 step: one matrix product over its gathered patches.

use tch::nn;
use tch::Tensor;

/// Output side of a stride-`stride` convolution padded by k/2.
pub(super) fn conv_side(side: i64, kernel: i64, stride: i64) -> i64 {
    (side + 2 * (kernel / 2) - kernel) / stride + 1
}

/// A convolution of one observation (`x` [1, C, H, W], square, padding
/// k/2) as one matrix product over its k × k patches, gathered in plain
/// Rust: no gradient reaches `x`, and a trace would record the patches as a
/// constant. For these small maps libtorch's own batch-1 paths (im2col, or
/// oneDNN with a weight reorder per call) take about twice as long, and a
/// strided-view gather through its generic copy loop took a quarter of a
/// recommender call; a call is mostly its convolutions.
pub(super) fn conv_single(conv: &nn::Conv2D, x: &Tensor, stride: i64) -> Tensor {
    debug_assert!(!x.requires_grad(), "the patch gather is not differentiable");
    let [out_ch, in_ch, k, _] = conv.ws.size()[..] else {
        unreachable!("a 2-d convolution has a 4-d weight")
    };
    let side = x.size()[2];
    let out = conv_side(side, k, stride);
    let input = Vec::<f32>::try_from(x.flatten(0, -1))
        .expect("an encoder's input is a float tensor on the CPU");
    let patches = Tensor::from_slice(&gather_patches(
        &input,
        [in_ch, side, k, stride, out].map(|v| v as usize),
    ))
    .view([in_ch * k * k, out * out]);
    let bias = conv.bs.as_ref().expect("nn::conv2d has a bias");
    bias.view([out_ch, 1])
        .addmm(&conv.ws.view([out_ch, -1]), &patches)
        .view([1, out_ch, out, out])
}

/// The patch matrix of a zero-padded (by k/2) convolution of a
/// [C, side, side] row-major image: row (c, ki, kj), column (oy, ox) holds
/// pixel (c, oy·stride + ki − k/2, ox·stride + kj − k/2), or 0 outside.
fn gather_patches(image: &[f32], [channels, side, k, stride, out]: [usize; 5]) -> Vec<f32> {
    let pad = k / 2;
    // For each kernel offset, the output indices o whose input index
    // o·stride + offset − pad lies in [0, side).
    let inside: Vec<(usize, usize)> = (0..k)
        .map(|offset| {
            let first = pad.saturating_sub(offset).div_ceil(stride).min(out);
            let end = (side + pad)
                .saturating_sub(offset)
                .div_ceil(stride)
                .min(out);
            (first, end.max(first))
        })
        .collect();
    let cols = out * out;
    let mut patches = vec![0.0; channels * k * k * cols];
    let mut rows = patches.chunks_exact_mut(cols);
    for plane in image.chunks_exact(side * side).take(channels) {
        for (ki, &(y0, y1)) in inside.iter().enumerate() {
            for (kj, &(x0, x1)) in inside.iter().enumerate() {
                let row = rows.next().expect("one row per channel and kernel offset");
                if x0 == x1 {
                    continue; // this offset sees only padding
                }
                for oy in y0..y1 {
                    let start = (oy * stride + ki - pad) * side + x0 * stride + kj - pad;
                    let src = plane[start..].iter().step_by(stride);
                    for (d, &v) in row[oy * out + x0..oy * out + x1].iter_mut().zip(src) {
                        *d = v;
                    }
                }
            }
        }
    }
    patches
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind};

    #[test]
    fn a_single_observation_convolves_as_libtorch_does() {
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let cfg = nn::ConvConfig {
            stride: 2,
            padding: 2,
            ..Default::default()
        };
        // The encoder's shapes: 5 × 5 on an even side, 3 × 3 on an even and an odd one.
        let k3 = nn::ConvConfig { padding: 1, ..cfg };
        for (conv, x) in [
            (
                nn::conv2d(vs.root() / "a", 2, 64, 5, cfg),
                Tensor::randn([1, 2, 20, 20], (Kind::Float, Device::Cpu)),
            ),
            (
                nn::conv2d(vs.root() / "c", 64, 32, 3, k3),
                Tensor::randn([1, 64, 10, 10], (Kind::Float, Device::Cpu)),
            ),
            (
                nn::conv2d(vs.root() / "b", 32, 8, 3, k3),
                Tensor::randn([1, 32, 5, 5], (Kind::Float, Device::Cpu)),
            ),
            // A kernel wider than the padded map reaches past it on both sides.
            (
                nn::conv2d(
                    vs.root() / "d",
                    1,
                    4,
                    7,
                    nn::ConvConfig { padding: 3, ..cfg },
                ),
                Tensor::randn([1, 1, 2, 2], (Kind::Float, Device::Cpu)),
            ),
        ] {
            let ours = conv_single(&conv, &x, 2);
            let theirs = x.apply(&conv);
            assert_eq!(ours.size(), theirs.size());
            let worst = (ours - theirs).abs().max().double_value(&[]);
            assert!(worst < 1e-4, "largest difference {worst}");
        }
    }
}
