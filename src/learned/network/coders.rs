//! The CNN encoders of the maps and the egocentric grid, and the
//! reconstruction decoders that shape them.

use tch::nn;
use tch::Tensor;

use super::config::NetworkConfig;

/// Output side of a stride-`stride` convolution padded by k/2.
pub fn conv_side(side: i64, kernel: i64, stride: i64) -> i64 {
    (side + 2 * (kernel / 2) - kernel) / stride + 1
}

pub(super) struct Encoder {
    pub(super) convs: Vec<nn::Conv2D>,
    pub(super) stride: i64,
    pub(super) fc: nn::Linear,
}

impl Encoder {
    /// The encoder and the side of its last feature map.
    pub(super) fn new(
        p: &nn::Path,
        in_channels: i64,
        side: i64,
        cfg: &NetworkConfig,
    ) -> (Self, Vec<i64>) {
        let mut convs = Vec::new();
        let mut sides = vec![side];
        let mut ch = in_channels;
        for (i, (&c, &k)) in cfg.conv_channels.iter().zip(&cfg.conv_kernels).enumerate() {
            let conv_cfg = nn::ConvConfig {
                stride: cfg.conv_stride,
                padding: k / 2,
                ..Default::default()
            };
            convs.push(nn::conv2d(p / format!("conv{i}"), ch, c, k, conv_cfg));
            sides.push(conv_side(
                *sides.last().expect("non-empty"),
                k,
                cfg.conv_stride,
            ));
            ch = c;
        }
        let last = *sides.last().expect("non-empty");
        let fc = nn::linear(p / "fc", ch * last * last, cfg.latent, Default::default());
        let stride = cfg.conv_stride;
        (Self { convs, stride, fc }, sides)
    }

    pub(super) fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        for c in &self.convs {
            h = h.apply(c).relu();
        }
        h.flatten(1, -1).apply(&self.fc).relu()
    }
}

/// Reconstructs an encoder's input from its code: FC to the last feature
/// map's shape, then transposed convolutions mirroring the encoder.
pub(super) struct Decoder {
    fc: nn::Linear,
    deconvs: Vec<nn::ConvTranspose2D>,
    seed: [i64; 3],
}

impl Decoder {
    /// `sides` are the encoder's feature-map sides, input first.
    pub(super) fn new(p: &nn::Path, out_channels: i64, sides: &[i64], cfg: &NetworkConfig) -> Self {
        let seed_ch = cfg.conv_channels[2];
        let seed_side = sides[3];
        let fc = nn::linear(
            p / "fc",
            cfg.latent,
            seed_ch * seed_side * seed_side,
            Default::default(),
        );
        let chans = [
            seed_ch,
            cfg.decoder_channels[0],
            cfg.decoder_channels[1],
            out_channels,
        ];
        let mut deconvs = Vec::new();
        for i in 0..3 {
            // Layer i undoes encoder layer 2 − i: from sides[3 − i] to sides[2 − i].
            let k = cfg.conv_kernels[2 - i];
            let (from, to) = (sides[3 - i], sides[2 - i]);
            let pad = k / 2;
            let natural = (from - 1) * cfg.conv_stride - 2 * pad + k;
            let deconv_cfg = nn::ConvTransposeConfig {
                stride: cfg.conv_stride,
                padding: pad,
                output_padding: to - natural,
                ..Default::default()
            };
            deconvs.push(nn::conv_transpose2d(
                p / format!("deconv{i}"),
                chans[i],
                chans[i + 1],
                k,
                deconv_cfg,
            ));
        }
        Self {
            fc,
            deconvs,
            seed: [seed_ch, seed_side, seed_side],
        }
    }

    /// Logits of the reconstruction.
    pub(super) fn forward(&self, code: &Tensor) -> Tensor {
        let n = code.size()[0];
        let mut h = code
            .apply(&self.fc)
            .relu()
            .view([n, self.seed[0], self.seed[1], self.seed[2]]);
        let last = self.deconvs.len() - 1;
        for (i, d) in self.deconvs.iter().enumerate() {
            h = h.apply(d);
            if i < last {
                h = h.relu();
            }
        }
        h
    }
}
