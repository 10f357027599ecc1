//! Behaviour cloning and aggregation (DAgger, with takeover): expert
//! demonstrations, labelled policy rollouts and fitting on whole episodes.

use std::time::Instant;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tch::nn;
use tch::{Device, Kind, Tensor};

use super::adam::Adam;
use super::config::{ActionLoss, CloningConfig, TrainConfig};
use super::curve::CurveRow;
use super::lockstep::{lockstep, Labeller};
use super::store::StoredEpisode;
use super::{Phase, Trainer};
use crate::config::ExperimentConfig;
use crate::env::MapGroup;
use crate::learned::env::{demonstrate, Labelling};
use crate::learned::network::{save_weights, Heads, LstmState, ObservationBatch, PolicyNet};
use crate::learned::symmetry::Symmetry;
use crate::observation::PolicyObservation;
use crate::planners::{self, PlannerFiles};
use crate::recommender::{names, GreedyConfig, GreedyRecommender, ViewpointRecommender};
use crate::util::mix_seed;
use crate::util::Progress;
use crate::world::Scene;

impl<'a> Trainer<'a> {
    /// Behaviour cloning: demonstrations, then `epochs` passes.
    pub(super) fn clone_expert(&mut self) -> anyhow::Result<()> {
        let recipe = self.recipe;
        let c = &recipe.cloning;
        let total = c.epochs + c.dagger_rounds * c.dagger_epochs;
        if total == 0 {
            self.state.phase = Phase::Ppo;
            return Ok(());
        }
        let started = Instant::now();
        self.progress = Progress::new(
            total as u64,
            self.state.cloning_epochs_done as u64,
            "cloning epochs",
        );
        self.progress.doing("expert demonstrations");
        let mut data = self.demonstrations()?;
        let steps: usize = data.iter().map(|d| d.record.labels.len()).sum();
        let mut collected_reward = mean_reward(&data);
        self.progress.say(format!(
            "cloning: {} expert episodes, {steps} policy steps, mean reward {collected_reward:.2}, {:.0} s",
            data.len(),
            started.elapsed().as_secs_f64()
        ));
        if self.state.cloning_epochs_done == 0 {
            self.state.policy_steps = steps as u64;
        }
        let done = self.state.cloning_epochs_done;
        if let Some(reward) = self.replay_rounds(done, &mut data)? {
            collected_reward = reward;
        }
        let mut opt = Adam::new(&self.vs, c.learning_rate);
        if done > 0 && done < total {
            opt.load(&self.checkpoint.optimizer_path())?;
        }
        for epoch in done..total {
            if let Some(round) = (0..c.dagger_rounds).find(|&r| self.round_start(r) == epoch) {
                std::fs::create_dir_all(&self.checkpoint.dir)?;
                save_weights(&self.vs, &self.checkpoint.round_path(round))?;
                let (new, reward) = self.aggregate(round, &self.net)?;
                self.state.policy_steps += new
                    .iter()
                    .map(|d| d.record.labels.len() as u64)
                    .sum::<u64>();
                data.extend(new);
                collected_reward = reward;
            }
            let [actor, value, recon] = self.cloning_epoch(&mut opt, &data, epoch)?;
            self.progress.inc();
            let stored_mb = data.iter().map(StoredEpisode::heap_bytes).sum::<usize>() as f64 / 1e6;
            self.progress.say(format!(
                "cloning epoch {}/{total}: {} episodes ({} labelled steps, {stored_mb:.0} MB stored), action {actor:.4}, value {value:.4}, reconstruction {recon:.4}, {:.0} s",
                epoch + 1,
                data.len(),
                data.iter().map(|d| d.record.labels.len()).sum::<usize>(),
                self.wall_s()
            ));
            // Evaluate where a stage of the schedule ends: after plain
            // cloning and after each aggregation round.
            let stage_end = (0..=c.dagger_rounds).any(|r| self.round_start(r) == epoch + 1);
            let eval = if stage_end {
                Some(self.evaluate_and_keep(Phase::Cloning, epoch + 1)?)
            } else {
                None
            };
            self.state.rows.push(CurveRow {
                phase: Phase::Cloning,
                iteration: epoch + 1,
                policy_steps: self.state.policy_steps,
                episodes: data.len(),
                mean_episode_reward: Some(collected_reward),
                actor_loss: actor,
                value_loss: value,
                reconstruction_loss: recon,
                eval_reward: eval.as_ref().map(|e| e.reward_mean),
                eval_failure_pct: eval.as_ref().map(|e| e.failure_pct),
                wall_s: self.wall_s(),
            });
            self.state.cloning_epochs_done = epoch + 1;
            if epoch + 1 == total {
                self.state.phase = Phase::Ppo;
            }
            if self.save_checkpoint(Some(&opt))? {
                return Ok(());
            }
        }
        if self.state.cloning_epochs_done >= total {
            self.state.phase = Phase::Ppo;
        }
        self.progress.finish();
        Ok(())
    }

    /// After a resume, the aggregation rounds already collected before epoch
    /// `done` collected again into `data` from the weights they were
    /// collected with (rollouts are deterministic); the last one's reward.
    fn replay_rounds(
        &self,
        done: usize,
        data: &mut Vec<StoredEpisode>,
    ) -> anyhow::Result<Option<f64>> {
        let mut collected_reward = None;
        for round in 0..self.recipe.cloning.dagger_rounds {
            if self.round_start(round) < done {
                let vs = nn::VarStore::new(Device::Cpu);
                let net = PolicyNet::new(
                    &vs.root(),
                    &self.recipe.network,
                    self.shape,
                    self.net.action_half_extent_m(),
                );
                crate::learned::network::load_weights(&vs, &self.checkpoint.round_path(round))?;
                let (new, reward) = self.aggregate(round, &net)?;
                data.extend(new);
                collected_reward = Some(reward);
            }
        }
        Ok(collected_reward)
    }

    /// One pass over `data` in shuffled batches of whole episodes; the
    /// step-weighted mean (action, value, reconstruction) losses.
    fn cloning_epoch(
        &self,
        opt: &mut Adam,
        data: &[StoredEpisode],
        epoch: usize,
    ) -> anyhow::Result<[f64; 3]> {
        let c = &self.recipe.cloning;
        let mut rng =
            ChaCha8Rng::seed_from_u64(mix_seed(&[self.recipe.seed, 0xc10e, epoch as u64]));
        let batches = episode_batches(data, c.batch_episodes, &mut rng);
        let (mut sums, mut weight) = ([0.0f64; 3], 0.0);
        for batch in &batches {
            // Each batch sees the world under one of its symmetries (or as drawn).
            let symmetry = Symmetry::new(if c.symmetry_augmentation {
                rng.random_range(0..Symmetry::COUNT)
            } else {
                0
            });
            let losses = self.cloning_step(opt, data, batch, symmetry)?;
            let n = batch
                .iter()
                .map(|&i| data[i].record.labels.len())
                .sum::<usize>() as f64;
            for k in 0..3 {
                sums[k] += losses[k] * n;
            }
            weight += n;
        }
        Ok(sums.map(|s| s / weight))
    }

    /// The cloning epoch before which aggregation round `round` collects its data.
    pub(super) fn round_start(&self, round: usize) -> usize {
        let c = &self.recipe.cloning;
        c.epochs + round * c.dagger_epochs
    }

    /// DAgger round `round`: `net` (mean action) drives on fresh training
    /// maps while the expert labels every state it visits. Returns the
    /// labelled episodes and their mean reward (the policy's).
    pub(super) fn aggregate(
        &self,
        round: usize,
        net: &PolicyNet,
    ) -> anyhow::Result<(Vec<StoredEpisode>, f64)> {
        let c = &self.recipe.cloning;
        let started = Instant::now();
        self.progress
            .doing(format!("aggregation round {}", round + 1));
        let first = c.episodes_per_count + round * c.dagger_episodes_per_count;
        let scenes: Vec<(&Scene, &MapGroup)> = self
            .train_pool
            .groups
            .iter()
            .flat_map(|g| {
                g.scenes[first..first + c.dagger_episodes_per_count]
                    .iter()
                    .map(move |s| (&**s, g))
            })
            .collect();
        let (recipe, files) = (self.recipe, &self.files);
        let make = |group: &MapGroup| expert_for(recipe, files, group);
        let labeller = Labeller {
            make: &make,
            labelling: self.labelling(),
            takeover: c.takeover.as_ref(),
        };
        let runs = lockstep(net, &scenes, Some(&labeller))?;
        let demos: Vec<StoredEpisode> = runs.into_iter().filter_map(|r| r.demonstration).collect();
        let reward = mean_reward(&demos);
        let expert_steps: usize = demos
            .iter()
            .map(|d| d.record.expert_labelled.iter().filter(|&&e| e).count())
            .sum();
        self.progress.doing("");
        self.progress.say(format!(
            "aggregation round {}: {} policy episodes (mean reward {reward:.2}, {:.0} % succeeded), {} labelled steps ({expert_steps} by the expert), {:.0} s",
            round + 1,
            demos.len(),
            demos.iter().filter(|d| d.record.succeeded).count() as f64 / demos.len().max(1) as f64 * 100.0,
            demos.iter().map(|d| d.record.labels.len()).sum::<usize>(),
            started.elapsed().as_secs_f64()
        ));
        Ok((demos, reward))
    }

    /// What the expert's labelled steps record, for this recipe's network.
    fn labelling(&self) -> Labelling {
        Labelling {
            label: self.recipe.cloning.label,
            alternatives: self.recipe.cloning.expert_alternatives,
            action_grid: self.shape.action_grid,
            extras: self.shape.extras,
        }
    }

    /// Expert episodes on the first `episodes_per_count` training maps of every group.
    pub(super) fn demonstrations(&self) -> anyhow::Result<Vec<StoredEpisode>> {
        let (recipe, files) = (self.recipe, &self.files);
        let (c, pool) = (&recipe.cloning, self.train_pool);
        let jobs: Vec<(&MapGroup, usize)> = pool
            .groups
            .iter()
            .flat_map(|g| (0..c.episodes_per_count).map(move |i| (g, i)))
            .collect();
        let labelling = self.labelling();
        jobs.par_iter()
            .map(|&(group, i)| {
                let mut expert = expert_for(recipe, files, group)?;
                demonstrate(&group.scenes[i], &group.config, expert.as_mut(), labelling)
                    .map(StoredEpisode::new)
            })
            .collect()
    }

    /// One gradient step on whole episodes; returns the (action, value,
    /// reconstruction) losses.
    pub(super) fn cloning_step(
        &self,
        opt: &mut Adam,
        demos: &[StoredEpisode],
        batch: &[usize],
        symmetry: Symmetry,
    ) -> anyhow::Result<[f64; 3]> {
        let c = &self.recipe.cloning;
        let data = self.cloning_batch(demos, batch);
        let refs: Vec<&PolicyObservation> = data.obs.iter().collect();
        let raw = ObservationBatch::from_observations(self.shape, &refs)?;
        let batch_obs = symmetry.observations(&raw);
        let (steps, b) = (data.steps as i64, batch.len() as i64);
        let keep = Tensor::ones([steps, b], (Kind::Float, Device::Cpu));
        let _ = keep.get(0).fill_(0.0);
        let init = LstmState::zeros(b, self.recipe.network.lstm_hidden);
        let reconstruct = c.reconstruction_weight > 0.0;
        let (heads, recon) = self
            .net
            .sequence(&batch_obs, steps, b, &init, &keep, reconstruct)?;
        let valid = Tensor::from_slice(&data.valid);
        let n = valid.sum(Kind::Float);
        let labels = symmetry.vectors(&Tensor::from_slice(&data.labels).view([steps * b, 2]));
        let per_step = self.action_loss(&heads, &data, &labels, symmetry)?;
        let action = (per_step * &valid).sum(Kind::Float) / &n;
        let value = (heads.value.huber_loss(
            &Tensor::from_slice(&data.targets),
            tch::Reduction::None,
            1.0,
        ) * &valid)
            .sum(Kind::Float)
            / &n;
        let recon = (recon * &valid).sum(Kind::Float) / &n;
        let loss = &action + &value * c.value_weight + &recon * c.reconstruction_weight;
        opt.backward_step_clip_norm(&loss, c.max_grad_norm);
        Ok([
            action.double_value(&[]),
            value.double_value(&[]),
            recon.double_value(&[]),
        ])
    }

    /// The episodes `batch` of `demos` step by step (time-major), padded to
    /// the longest by repeating each one's last step, masked out.
    fn cloning_batch(&self, demos: &[StoredEpisode], batch: &[usize]) -> CloningBatch {
        let c = &self.recipe.cloning;
        let b = batch.len();
        let steps = batch
            .iter()
            .map(|&i| demos[i].record.labels.len())
            .max()
            .unwrap_or(0);
        let scale = self.net.action_half_extent_m();
        // Every step's labels as a mixture of `width` weighted δ: the
        // expert's alternatives where recorded, else the label alone.
        let width = batch
            .iter()
            .flat_map(|&i| demos[i].record.alternatives.iter().map(Vec::len))
            .max()
            .unwrap_or(0)
            .max(1);
        let mut out = CloningBatch {
            steps,
            width,
            obs: Vec::with_capacity(steps * b),
            labels: Vec::with_capacity(steps * b * 2),
            targets: Vec::with_capacity(steps * b),
            valid: Vec::with_capacity(steps * b),
            expert: Vec::with_capacity(steps * b),
            mixture: Vec::with_capacity(steps * b * width * 2),
            mixture_weights: Vec::with_capacity(steps * b * width),
        };
        let returns: Vec<Vec<f32>> = batch
            .iter()
            .map(|&i| demos[i].record.returns(self.recipe.ppo.gamma))
            .collect();
        for step in 0..steps {
            for (&i, returns) in batch.iter().zip(&returns) {
                let d = &demos[i];
                // Past its end an episode repeats its last step, masked out.
                let s = step.min(d.record.labels.len() - 1);
                out.obs.push(d.observations[s].unpack());
                out.labels.extend_from_slice(&d.record.labels[s]);
                let alternatives = d.record.alternatives.get(s).filter(|a| !a.is_empty());
                let entries = alternatives.map_or(1, Vec::len);
                // The grid's expert labels move to `label_length_m` along their direction.
                let length = c.label_length_m.filter(|_| d.record.expert_labelled[s]);
                for k in 0..width {
                    let (w, delta) = match alternatives {
                        Some(a) if k < entries => a[k],
                        None if k == 0 => (1.0, d.record.labels[s]),
                        _ => (0.0, d.record.labels[s]),
                    };
                    out.mixture
                        .extend_from_slice(&with_length(delta, length, scale as f32));
                    out.mixture_weights.push(w);
                }
                out.targets.push(returns[s]);
                out.valid.push(if step < d.record.labels.len() {
                    1.0f32
                } else {
                    0.0
                });
                out.expert.push(if d.record.expert_labelled[s] {
                    1.0f32
                } else {
                    0.0
                });
            }
        }
        out
    }

    /// The action loss of every step, [T·B], against `labels` (the batch's
    /// labels under `symmetry`): the recipe's expert loss where the expert
    /// labelled, and with takeover the policy's own action kept elsewhere.
    fn action_loss(
        &self,
        heads: &Heads,
        data: &CloningBatch,
        labels: &Tensor,
        symmetry: Symmetry,
    ) -> anyhow::Result<Tensor> {
        let c = &self.recipe.cloning;
        let scale = self.net.action_half_extent_m();
        let squared_error = |labels: &Tensor| {
            ((&heads.mode - labels) / scale)
                .square()
                .sum_dim_intlist(1, false, Kind::Float)
        };
        // The grid head's loss on every step: the label mixture (a policy-
        // labelled step's mixture is its own action alone).
        let grid_loss = match c.action_loss {
            ActionLoss::CrossEntropy => {
                let n = labels.size()[0];
                let width = data.width as i64;
                let mixture = symmetry
                    .vectors(&Tensor::from_slice(&data.mixture).view([n * width, 2]))
                    .view([n, width, 2]);
                let weights = Tensor::from_slice(&data.mixture_weights).view([n, width]);
                Some(
                    heads
                        .grid_cross_entropy(&mixture, &weights, c.grid_label_spread_m)
                        .ok_or_else(|| {
                            anyhow::anyhow!(
                                "cloning.action_loss = \"cross_entropy\" needs a grid head"
                            )
                        })?,
                )
            }
            _ => None,
        };
        let expert_loss = match (&grid_loss, c.action_loss) {
            (Some(loss), _) => loss.shallow_clone(),
            (None, ActionLoss::DirectionAndLength) => {
                direction_and_length_loss(&heads.mode, labels, c.label_length_m, scale)
            }
            (None, _) => squared_error(labels),
        };
        // Where the policy drove, its own action is kept: by squared error
        // (whatever the Gaussian's expert loss) or by the grid's cross-entropy.
        Ok(match &c.takeover {
            Some(steps) => {
                let own_action_loss = match &grid_loss {
                    Some(loss) => loss.shallow_clone(),
                    None => squared_error(labels),
                };
                let expert = Tensor::from_slice(&data.expert);
                &expert * steps.expert_weight * expert_loss
                    + (expert.ones_like() - &expert) * own_action_loss
            }
            None => expert_loss,
        })
    }
}

/// A cloning batch's steps, time-major, as flat buffers.
struct CloningBatch {
    /// Steps of the longest episode.
    steps: usize,
    /// Label-mixture entries per step.
    width: usize,
    obs: Vec<PolicyObservation>,
    /// δ labels, m, world frame.
    labels: Vec<f32>,
    /// Discounted returns, the critic's targets.
    targets: Vec<f32>,
    /// 1.0 for a real step, 0.0 for padding.
    valid: Vec<f32>,
    /// 1.0 where the expert labelled the step.
    expert: Vec<f32>,
    /// `width` δ per step and their weights.
    mixture: Vec<f32>,
    mixture_weights: Vec<f32>,
}

/// Direction (cosine) and length fitted separately, [N]: `mode` the
/// network's actions, `labels` the expert's, both [N, 2] m.
fn direction_and_length_loss(
    mode: &Tensor,
    labels: &Tensor,
    label_length_m: Option<f64>,
    scale: f64,
) -> Tensor {
    let length = |v: &Tensor| {
        v.square()
            .sum_dim_intlist(1, false, Kind::Float)
            .clamp_min(1e-12)
            .sqrt()
    };
    let (got, want) = (length(mode), length(labels));
    let cosine = (mode * labels).sum_dim_intlist(1, false, Kind::Float) / (&got * &want);
    // An expert that stays put (no valid candidate) gives no direction.
    let directed = want.gt(1e-3).to_kind(Kind::Float);
    let target = match label_length_m {
        Some(l) => want.ones_like() * l,
        None => want,
    };
    (cosine.neg() + 1.0) * directed + ((got - target) / scale).square()
}

/// `delta` (m) moved along its direction to `length` m, each axis then
/// clamped to ±`half_extent_m`; as it is without a length or a direction.
fn with_length(delta: [f32; 2], length: Option<f64>, half_extent_m: f32) -> [f32; 2] {
    let norm = delta[0].hypot(delta[1]);
    match length {
        Some(l) if norm > 1e-6 => {
            delta.map(|v| (v / norm * l as f32).clamp(-half_extent_m, half_extent_m))
        }
        _ => delta,
    }
}

/// The cloning expert: a registered planner, the greedy one possibly with more candidates.
/// The expert of `group`'s episodes: its family's, or the recipe's.
fn expert_for(
    recipe: &TrainConfig,
    files: &PlannerFiles,
    group: &MapGroup,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    let c = &recipe.cloning;
    let name = group
        .family
        .and_then(|f| recipe.families[f].expert.as_deref())
        .unwrap_or(&c.expert);
    make_expert(c, name, files, &group.config)
}

pub(super) fn make_expert(
    c: &CloningConfig,
    expert: &str,
    files: &PlannerFiles,
    config: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    match (expert, c.expert_greedy_samples) {
        (names::GREEDY, Some(samples)) => {
            let mut g = GreedyConfig::load(&files.path(planners::GREEDY_TOML))?;
            g.samples = samples;
            Ok(Box::new(GreedyRecommender::new(g)))
        }
        (name, _) => planners::recommender(name, files, config),
    }
}

/// Episodes in batches of about equal length: shuffled, then sorted by
/// length within groups of four batches, so little of a batch is padding.
pub(super) fn episode_batches(
    demos: &[StoredEpisode],
    per_batch: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..demos.len()).collect();
    order.shuffle(rng);
    let mut batches = Vec::new();
    for group in order.chunks(4 * per_batch) {
        let mut group = group.to_vec();
        group.sort_by_key(|&i| demos[i].record.labels.len());
        batches.extend(group.chunks(per_batch).map(<[usize]>::to_vec));
    }
    batches.shuffle(rng);
    batches
}

pub(super) fn mean_reward(demos: &[StoredEpisode]) -> f64 {
    demos.iter().map(|d| d.record.reward()).sum::<f64>() / demos.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learned::env::Demonstration;

    #[test]
    fn labels_move_along_their_direction_to_the_length_inside_the_square() {
        assert_eq!(with_length([0.6, 0.8], Some(4.0), 4.0), [2.4, 3.2]);
        assert_eq!(with_length([3.0, 0.0], Some(4.0), 4.0), [4.0, 0.0]);
        // A diagonal at 5 m would leave the square: clamped per axis.
        assert_eq!(with_length([1.0, 1.0], Some(8.0), 4.0), [4.0, 4.0]);
        // Staying has no direction; no length keeps the label.
        assert_eq!(with_length([0.0, 0.0], Some(4.0), 4.0), [0.0, 0.0]);
        assert_eq!(with_length([0.6, 0.8], None, 4.0), [0.6, 0.8]);
    }

    #[test]
    fn episode_batches_hold_each_episode_once_with_neighbours_in_length() {
        // Lengths 8, 7, …, 1: one group of 4 batches of 2; within it the
        // batches are neighbours in length whatever the shuffle.
        let demos: Vec<StoredEpisode> = (1..=8)
            .rev()
            .map(|len| StoredEpisode {
                record: Demonstration {
                    labels: vec![[0.0, 0.0]; len],
                    ..Demonstration::default()
                },
                ..StoredEpisode::default()
            })
            .collect();
        for seed in 0..5 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let batches = episode_batches(&demos, 2, &mut rng);
            let mut lengths: Vec<Vec<usize>> = batches
                .iter()
                .map(|b| {
                    let mut l: Vec<usize> =
                        b.iter().map(|&i| demos[i].record.labels.len()).collect();
                    l.sort_unstable();
                    l
                })
                .collect();
            lengths.sort();
            assert_eq!(lengths, [[1, 2], [3, 4], [5, 6], [7, 8]]);
        }
        // More episodes than a group: every one exactly once.
        let many: Vec<StoredEpisode> = (0..21)
            .map(|i| StoredEpisode {
                record: Demonstration {
                    labels: vec![[0.0, 0.0]; 1 + i % 5],
                    ..Demonstration::default()
                },
                ..StoredEpisode::default()
            })
            .collect();
        let mut seen: Vec<usize> = episode_batches(&many, 3, &mut ChaCha8Rng::seed_from_u64(1))
            .into_iter()
            .flatten()
            .collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..21).collect::<Vec<_>>());
    }
}
