//! What the recurrent core carries and what the heads give: the LSTM
//! state, the action distributions with their log-densities, entropies and
//! the cloning losses.

use tch::{Device, Kind, Tensor};

use crate::observation::ActionGrid;

/// The LSTM state, h and c, each [N, lstm_hidden].
#[derive(Debug)]
pub struct LstmState {
    pub h: Tensor,
    pub c: Tensor,
}

impl LstmState {
    pub fn zeros(batch: i64, hidden: i64) -> Self {
        Self {
            h: Tensor::zeros([batch, hidden], (Kind::Float, Device::Cpu)),
            c: Tensor::zeros([batch, hidden], (Kind::Float, Device::Cpu)),
        }
    }

    pub fn detach(&self) -> Self {
        Self {
            h: self.h.detach(),
            c: self.c.detach(),
        }
    }

    /// Zeroes the rows where `keep` ([N], 1.0 = keep, 0.0 = reset) is 0.
    pub fn masked(&self, keep: &Tensor) -> Self {
        let k = keep.unsqueeze(1);
        Self {
            h: &self.h * &k,
            c: &self.c * &k,
        }
    }
}

/// What the heads give for a batch: the distribution of δ (m, world
/// frame), its deterministic action and the value.
#[derive(Debug)]
pub struct Heads {
    /// The distribution's most likely action, taken at evaluation, [N, 2],
    /// m, inside the action square: the Gaussian's mean, or the grid's most
    /// likely feasible point.
    pub mode: Tensor,
    pub distribution: ActionDistribution,
    /// State value, [N], in units of the normalised episode reward.
    pub value: Tensor,
}

/// The actor's distribution over δ.
#[derive(Debug)]
pub enum ActionDistribution {
    /// Diagonal Gaussian around [`Heads::mode`] (the paper's head).
    Gaussian {
        /// Log standard deviation of δ, [N, 2], ln m.
        log_std: Tensor,
    },
    /// Categorical over the points of an action grid.
    Grid {
        /// Log-probability of each point, [N, G²]; about −10⁹ where infeasible.
        log_probs: Tensor,
        /// 1.0 where the point is feasible, [N, G²].
        feasible: Tensor,
        /// δ of each point, [G², 2], m.
        points: Tensor,
        grid: ActionGrid,
        half_extent_m: f64,
    },
}

/// Added to the logits of infeasible points: finite (0 · it stays 0 in a
/// cross-entropy), and far below any logit a trained network produces.
pub(super) const INFEASIBLE_LOGIT: f64 = -1e9;

impl Heads {
    /// Draws δ, [N, 2], m: Gaussian noise around the mean, or a point of the grid.
    pub fn sample(&self) -> Tensor {
        match &self.distribution {
            ActionDistribution::Gaussian { log_std } => {
                &self.mode + log_std.exp() * Tensor::randn_like(&self.mode)
            }
            ActionDistribution::Grid {
                log_probs, points, ..
            } => {
                let index = log_probs.exp().multinomial(1, true).squeeze_dim(1);
                points.index_select(0, &index)
            }
        }
    }

    /// Log-density (Gaussian) or log-probability (grid; `actions` must be
    /// grid points) of `actions` [N, 2], [N].
    pub fn log_prob(&self, actions: &Tensor) -> Tensor {
        match &self.distribution {
            ActionDistribution::Gaussian { log_std } => {
                gaussian_log_prob(actions, &self.mode, log_std)
            }
            ActionDistribution::Grid {
                log_probs,
                grid,
                half_extent_m,
                ..
            } => {
                let h = grid.spacing_m(*half_extent_m);
                let cr = ((actions + *half_extent_m) / h)
                    .round()
                    .to_kind(Kind::Int64)
                    .clamp(0, grid.points_per_side as i64 - 1);
                let index = cr.select(1, 1) * grid.points_per_side as i64 + cr.select(1, 0);
                log_probs
                    .gather(1, &index.unsqueeze(1), false)
                    .squeeze_dim(1)
            }
        }
    }

    /// Entropy of the distribution, [N] (nats; differential for the Gaussian).
    pub fn entropy(&self) -> Tensor {
        match &self.distribution {
            ActionDistribution::Gaussian { log_std } => gaussian_entropy(log_std),
            ActionDistribution::Grid { log_probs, .. } => {
                -(log_probs.exp() * log_probs).sum_dim_intlist(1, false, Kind::Float)
            }
        }
    }

    /// Mean spread of the actions, m: the Gaussian's standard deviation, or
    /// the grid distribution's root-mean-square distance from its mean.
    pub fn spread_m(&self) -> f64 {
        let spread = match &self.distribution {
            ActionDistribution::Gaussian { log_std } => log_std.exp().mean(Kind::Float),
            ActionDistribution::Grid {
                log_probs, points, ..
            } => {
                let p = log_probs.exp();
                let mean = p.matmul(points);
                let second = p.matmul(&points.square().sum_dim_intlist(1, true, Kind::Float));
                (second.squeeze_dim(1) - mean.square().sum_dim_intlist(1, false, Kind::Float))
                    .clamp_min(0.0)
                    .sqrt()
                    .mean(Kind::Float)
            }
        };
        spread.double_value(&[])
    }

    /// Cross-entropy of the grid distribution against a mixture of targets,
    /// [N]: each of the A labels of a step ([N, A, 2], m) spread over the
    /// feasible points by a Gaussian kernel of width `spread_m` (onto the
    /// nearest feasible point alone when `spread_m` is 0), mixed with
    /// `weights` [N, A] (summing to 1 per step). `None` for the Gaussian head.
    pub fn grid_cross_entropy(
        &self,
        labels: &Tensor,
        weights: &Tensor,
        spread_m: f64,
    ) -> Option<Tensor> {
        let ActionDistribution::Grid {
            log_probs,
            feasible,
            points,
            ..
        } = &self.distribution
        else {
            return None;
        };
        // [N, A, K]: every label against every point.
        let squared_distance = (points.view([1, 1, -1, 2]) - labels.unsqueeze(2))
            .square()
            .sum_dim_intlist(3, false, Kind::Float);
        let infeasible = ((feasible.ones_like() - feasible) * -INFEASIBLE_LOGIT).unsqueeze(1);
        let per_label = if spread_m > 0.0 {
            (squared_distance / (-2.0 * spread_m * spread_m) - infeasible).softmax(2, Kind::Float)
        } else {
            let nearest = (squared_distance + &infeasible).argmin(2, true);
            let shape = [labels.size()[0], labels.size()[1], feasible.size()[1]];
            Tensor::zeros(shape, (Kind::Float, Device::Cpu)).scatter_value(2, &nearest, 1.0)
        };
        let target = (per_label * weights.unsqueeze(2)).sum_dim_intlist(1, false, Kind::Float);
        Some(-(target * log_probs).sum_dim_intlist(1, false, Kind::Float))
    }
}

/// Log-density of a diagonal Gaussian, summed over the action axes, [N].
pub fn gaussian_log_prob(x: &Tensor, mean: &Tensor, log_std: &Tensor) -> Tensor {
    let z = (x - mean) / log_std.exp();
    (z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln()).sum_dim_intlist(
        1,
        false,
        Kind::Float,
    )
}

/// Differential entropy of a diagonal Gaussian, [N].
pub fn gaussian_entropy(log_std: &Tensor) -> Tensor {
    (log_std + 0.5 * (1.0 + (2.0 * std::f64::consts::PI).ln())).sum_dim_intlist(
        1,
        false,
        Kind::Float,
    )
}

/// An observation batch's action-grid mask, flattened to [N, G²]; an
/// error for a batch without one (built for a Gaussian-head network).
pub(super) fn grid_mask(feasible: Option<&Tensor>) -> anyhow::Result<Tensor> {
    match feasible {
        Some(mask) => Ok(mask.flatten(1, -1)),
        None => anyhow::bail!(
            "the observation batch has no action-grid mask; a grid-head network needs one (observations made for its ObservationShape carry it)"
        ),
    }
}

/// The grid actor's logits with the infeasible points pushed out of reach.
pub(super) fn masked_logits(logits: &Tensor, feasible: &Tensor) -> Tensor {
    logits + (feasible.ones_like() - feasible) * INFEASIBLE_LOGIT
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_log_density_and_entropy_match_the_formulas() {
        let x = Tensor::from_slice(&[1.0f32, 2.0]).view([1, 2]);
        let mean = Tensor::from_slice(&[0.0f32, 2.0]).view([1, 2]);
        let log_std = Tensor::from_slice(&[0.0f32, 2.0f32.ln()]).view([1, 2]);
        // Axis 0: z = 1, σ = 1; axis 1: z = 0, σ = 2.
        let tau = std::f64::consts::TAU;
        let log_prob = gaussian_log_prob(&x, &mean, &log_std).double_value(&[0]);
        assert!(
            (log_prob - (-0.5 - 2f64.ln() - tau.ln())).abs() < 1e-5,
            "{log_prob}"
        );
        let entropy = gaussian_entropy(&log_std).double_value(&[0]);
        assert!(
            (entropy - (2f64.ln() + 1.0 + tau.ln())).abs() < 1e-5,
            "{entropy}"
        );
    }
}
