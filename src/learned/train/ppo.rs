//! Recurrent PPO with the MPC in the loop: rollouts, GAE, the clipped
//! surrogate update.

use std::sync::Arc;
use std::time::Instant;

use anyhow::anyhow;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tch::{Device, Kind, Tensor};

use super::adam::Adam;
use super::curve::{plateau_row, CurveRow};
use super::lockstep::{displacements, policy_step};
use super::{Phase, Trainer};
use crate::learned::env::{EnvStep, TrainEnv};
use crate::learned::network::{sequence_rows, Heads, LstmState, ObservationBatch};
use crate::observation::PolicyObservation;
use crate::recommender::PolicyObserver;
use crate::util::mix_seed;
use crate::util::Progress;

impl<'a> Trainer<'a> {
    /// Recurrent PPO from the current weights.
    pub(super) fn ppo(&mut self) -> anyhow::Result<()> {
        let recipe = self.recipe;
        let p = &recipe.ppo;
        let first = self.state.ppo_iterations_done;
        let mut opt = Adam::new(&self.vs, p.learning_rate);
        if first > 0 {
            opt.load(&self.checkpoint.optimizer_path())?;
        }
        let (mut envs, mut lstm, mut keep) = self.fresh_episodes(first)?;
        self.progress = Progress::new(p.iterations as u64, first as u64, "PPO iterations");
        for iteration in first..p.iterations {
            let iteration_started = Instant::now();
            // Fresh episodes wherever a resume could start, so that a resumed
            // run is the uninterrupted one.
            if iteration != first && iteration % p.checkpoint_every_iterations == 0 {
                (envs, lstm, keep) = self.fresh_episodes(iteration)?;
            }
            tch::manual_seed(mix_seed(&[self.recipe.seed, 0x990, iteration as u64]) as i64);
            let allowed = recipe.curriculum_at(iteration).to_vec();
            let rollout = self.rollout(&mut envs, &mut lstm, &mut keep, &allowed)?;
            let collection_s = iteration_started.elapsed().as_secs_f64();
            self.state.policy_steps += (p.envs * p.horizon_steps) as u64;
            let actor_on = iteration >= p.critic_warmup_iterations;
            let losses = self.ppo_update(&mut opt, &rollout, actor_on)?;
            let iteration_s = iteration_started.elapsed().as_secs_f64();
            let steps_per_s = (p.envs * p.horizon_steps) as f64 / iteration_s;
            let done = iteration + 1;
            let evaluate = done % p.eval_every_iterations == 0 || done == p.iterations;
            let eval = if evaluate {
                Some(self.evaluate_and_keep(Phase::Ppo, done)?)
            } else {
                None
            };
            let mean_reward = (!rollout.ended.is_empty())
                .then(|| rollout.ended.iter().sum::<f64>() / rollout.ended.len() as f64);
            self.progress.inc();
            self.progress.say(format!(
                "ppo {done}/{}: obstacles {allowed:?}, {} episodes ended{}, policy {:.4}, value {:.4}, action spread {:.2} m, {steps_per_s:.0} policy steps/s (collection {collection_s:.1} s, update {:.1} s), {:.0} s",
                p.iterations,
                rollout.ended.len(),
                mean_reward.map_or(String::new(), |r| format!(" (mean reward {r:.2})")),
                losses[0],
                losses[1],
                losses[3],
                iteration_s - collection_s,
                self.wall_s()
            ));
            self.state.rows.push(CurveRow {
                phase: Phase::Ppo,
                iteration: done,
                policy_steps: self.state.policy_steps,
                episodes: rollout.ended.len(),
                mean_episode_reward: mean_reward,
                actor_loss: losses[0],
                value_loss: losses[1],
                reconstruction_loss: losses[2],
                eval_reward: eval.as_ref().map(|e| e.reward_mean),
                eval_failure_pct: eval.as_ref().map(|e| e.failure_pct),
                wall_s: self.wall_s(),
            });
            self.state.ppo_iterations_done = done;
            let flat = p
                .stop_when_flat_steps
                .filter(|&steps| eval.is_some() && plateau_row(&self.state.rows, steps).is_some());
            if let Some(steps) = flat {
                let best = self.state.best.as_ref().map_or(String::new(), |b| {
                    format!(
                        " ({:.2} at {:?} iteration {})",
                        b.eval.reward_mean, b.phase, b.iteration
                    )
                });
                self.progress.say(format!(
                    "PPO ends at iteration {done} of {}: no held-out evaluation beat the best{best} in the last {steps} policy steps",
                    p.iterations
                ));
            }
            if done == p.iterations || flat.is_some() {
                self.state.phase = Phase::Done;
            }
            let last = self.state.phase == Phase::Done;
            if done % p.checkpoint_every_iterations == 0 || last {
                let paused = self.save_checkpoint(Some(&opt))?;
                if paused || last {
                    break;
                }
            }
        }
        if p.iterations == 0 || first >= p.iterations {
            self.state.phase = Phase::Done;
        }
        self.progress.finish();
        Ok(())
    }

    /// Fresh environments for PPO starting at `iteration`, with their LSTM
    /// state zero and every `keep` 0.0 (each episode starts at the next step).
    pub(super) fn fresh_episodes(
        &self,
        iteration: usize,
    ) -> anyhow::Result<(Vec<TrainEnv>, LstmState, Vec<f32>)> {
        let allowed = self.recipe.curriculum_at(iteration);
        let envs = (0..self.recipe.ppo.envs)
            .map(|e| {
                let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(&[
                    self.recipe.seed,
                    0xe4,
                    iteration as u64,
                    e as u64,
                ]));
                let group = self.train_pool.draw(allowed, &mut rng)?;
                let scene = group.draw(&mut rng);
                let observer = PolicyObserver::new(self.shape.extras, self.shape.action_grid);
                TrainEnv::new(Arc::clone(&group.config), scene, observer, rng)
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let lstm = LstmState::zeros(envs.len() as i64, self.recipe.network.lstm_hidden);
        let keep = vec![0.0f32; envs.len()];
        Ok((envs, lstm, keep))
    }

    /// Every environment's observation and one batched forward pass from
    /// `lstm`, zeroed where `keep` is 0.0: the batch, its codes, the heads
    /// and the next state.
    pub(super) fn act(
        &self,
        envs: &mut [TrainEnv],
        lstm: &LstmState,
        keep: &[f32],
    ) -> anyhow::Result<(ObservationBatch, Tensor, Heads, LstmState)> {
        let observations: Vec<PolicyObservation> = envs
            .par_iter_mut()
            .map(TrainEnv::observation)
            .collect::<anyhow::Result<_>>()?;
        policy_step(
            &self.net,
            &observations,
            &lstm.masked(&Tensor::from_slice(keep)),
        )
    }

    /// One lockstep step: every environment's observation, one batched
    /// forward pass, sampled actions, and every environment advanced by one
    /// policy step with its MPC. Moves `lstm` on and sets `keep` to 0.0
    /// where an episode ended.
    pub(super) fn lockstep_step(
        &self,
        envs: &mut [TrainEnv],
        lstm: &mut LstmState,
        keep: &mut [f32],
        allowed: &[usize],
    ) -> anyhow::Result<(StepRecord, Vec<EnvStep>)> {
        let (obs, codes, heads, next) = self.act(envs, lstm, keep)?;
        *lstm = next;
        let action = heads.sample();
        let log_prob = heads.log_prob(&action);
        let deltas = displacements(&action, self.net.action_half_extent_m())?;
        let pool = self.train_pool;
        let outcomes: Vec<EnvStep> = envs
            .par_iter_mut()
            .zip(deltas)
            .map(|(env, delta)| env.step(delta, pool, allowed))
            .collect::<anyhow::Result<_>>()?;
        for (k, o) in keep.iter_mut().zip(&outcomes) {
            *k = if o.done { 0.0 } else { 1.0 };
        }
        let record = StepRecord {
            obs,
            codes,
            action,
            log_prob,
            value: heads.value,
        };
        Ok((record, outcomes))
    }

    /// Steps every environment `horizon_steps` times with sampled actions.
    /// `lstm` and `keep` (0.0 where an episode starts at the next step)
    /// carry over between iterations.
    pub(super) fn rollout(
        &self,
        envs: &mut [TrainEnv],
        lstm: &mut LstmState,
        keep: &mut [f32],
        allowed: &[usize],
    ) -> anyhow::Result<Rollout> {
        let p = &self.recipe.ppo;
        let (s, e) = (p.horizon_steps, p.envs);
        let initial = lstm.detach();
        let mut steps = Vec::with_capacity(s);
        let mut ended = Vec::new();
        let mut keeps = Vec::with_capacity(s * e);
        let mut rewards = Vec::with_capacity(s * e);
        let mut dones = Vec::with_capacity(s * e);
        for _ in 0..s {
            keeps.extend_from_slice(keep);
            let (record, outcomes) = self.lockstep_step(envs, lstm, keep, allowed)?;
            for o in &outcomes {
                rewards.push(o.reward as f32);
                dones.push(if o.done { 1.0f32 } else { 0.0 });
                if let Some(end) = &o.ended {
                    ended.push(end.reward);
                }
            }
            steps.push(record);
        }
        // The value after the last step bootstraps the unfinished episodes.
        let (_, _, heads, _) = self.act(envs, lstm, keep)?;
        let values: Vec<f32> = Vec::<f32>::try_from(
            Tensor::stack(
                &steps
                    .iter()
                    .map(|r| r.value.shallow_clone())
                    .collect::<Vec<_>>(),
                0,
            )
            .flatten(0, -1),
        )
        .map_err(|e| anyhow!("reading values: {e}"))?;
        let last_value: Vec<f32> =
            Vec::<f32>::try_from(heads.value).map_err(|e| anyhow!("reading values: {e}"))?;
        let (advantages, returns) = gae(
            &rewards,
            &values,
            &dones,
            &last_value,
            e,
            p.gamma,
            p.gae_lambda,
        );
        let t = s as i64;
        let en = e as i64;
        let stack = |f: &dyn Fn(&StepRecord) -> Tensor| {
            Tensor::stack(&steps.iter().map(f).collect::<Vec<_>>(), 0)
        };
        let observations =
            ObservationBatch::concat(&steps.iter().map(|r| &r.obs).collect::<Vec<_>>());
        let inputs = if p.train_encoders {
            UpdateInputs::Observations(observations)
        } else {
            UpdateInputs::Codes {
                codes: stack(&|r| r.codes.shallow_clone()).flatten(0, 1),
                state: observations.state,
                feasible: observations.feasible,
            }
        };
        Ok(Rollout {
            inputs,
            actions: stack(&|r| r.action.shallow_clone()).view([t, en, 2]),
            log_probs: stack(&|r| r.log_prob.shallow_clone()).view([t, en]),
            keep: Tensor::from_slice(&keeps).view([t, en]),
            advantages: Tensor::from_slice(&advantages).view([t, en]),
            returns: Tensor::from_slice(&returns).view([t, en]),
            initial,
            ended,
        })
    }

    /// PPO epochs over minibatches of whole environment sequences; returns
    /// the mean (surrogate, value, reconstruction, action spread in m) over the steps.
    pub(super) fn ppo_update(
        &self,
        opt: &mut Adam,
        r: &Rollout,
        actor_on: bool,
    ) -> anyhow::Result<[f64; 4]> {
        let p = &self.recipe.ppo;
        let e = p.envs as i64;
        let per = e / p.minibatches as i64;
        let mut sums = [0.0f64; 4];
        let mut count = 0.0;
        for _ in 0..p.epochs {
            let order = Tensor::randperm(e, (Kind::Int64, Device::Cpu));
            for k in 0..p.minibatches as i64 {
                let idx = order.narrow(0, k * per, per);
                let losses = self.minibatch_update(opt, r, &idx, actor_on)?;
                for (sum, loss) in sums.iter_mut().zip(losses) {
                    *sum += loss;
                }
                count += 1.0;
            }
        }
        Ok(sums.map(|s| s / count))
    }

    /// One clipped-surrogate step on the environment sequences `idx` of
    /// `r`: (surrogate, value, reconstruction, action spread in m).
    pub(super) fn minibatch_update(
        &self,
        opt: &mut Adam,
        r: &Rollout,
        idx: &Tensor,
        actor_on: bool,
    ) -> anyhow::Result<[f64; 4]> {
        let p = &self.recipe.ppo;
        let t = p.horizon_steps as i64;
        let per = idx.size()[0];
        let n = t * per;
        let envs = p.envs as i64;
        let init = LstmState {
            h: r.initial.h.index_select(0, idx),
            c: r.initial.c.index_select(0, idx),
        };
        let keep = r.keep.index_select(1, idx);
        let (heads, recon) = match &r.inputs {
            UpdateInputs::Observations(observations) => {
                let obs = observations.sequences(t, envs, idx);
                self.net
                    .sequence(&obs, t, per, &init, &keep, p.reconstruction_weight > 0.0)?
            }
            UpdateInputs::Codes {
                codes,
                state,
                feasible,
            } => {
                let rows = |x: &Tensor| sequence_rows(x, t, envs, idx);
                let feasible = feasible.as_ref().map(rows);
                let heads = self.net.sequence_on_codes(
                    &rows(codes),
                    &rows(state),
                    feasible.as_ref(),
                    t,
                    per,
                    &init,
                    &keep,
                )?;
                (heads, Tensor::zeros([n], (Kind::Float, Device::Cpu)))
            }
        };
        let actions = r.actions.index_select(1, idx).reshape([n, 2]);
        let old_log_prob = r.log_probs.index_select(1, idx).reshape([n]);
        let adv = r.advantages.index_select(1, idx).reshape([n]);
        let adv = (&adv - adv.mean(Kind::Float)) / (adv.std(true) + 1e-8);
        let returns = r.returns.index_select(1, idx).reshape([n]);
        let log_prob = heads.log_prob(&actions);
        let ratio = (&log_prob - old_log_prob).exp();
        let surrogate = -(&ratio * &adv)
            .min_other(&(ratio.clamp(1.0 - p.clip, 1.0 + p.clip) * &adv))
            .mean(Kind::Float);
        let value = heads.value.huber_loss(&returns, tch::Reduction::Mean, 1.0);
        let entropy = heads.entropy().mean(Kind::Float);
        let recon = recon.mean(Kind::Float);
        let mut loss = &value * p.value_weight + &recon * p.reconstruction_weight;
        if actor_on {
            loss = loss + &surrogate - &entropy * p.entropy_weight;
        }
        opt.backward_step_clip_norm(&loss, p.max_grad_norm);
        Ok([
            surrogate.double_value(&[]),
            value.double_value(&[]),
            recon.double_value(&[]),
            heads.spread_m(),
        ])
    }
}

/// One policy step of the rollout, for all environments.
pub(super) struct StepRecord {
    obs: ObservationBatch,
    /// The encoders' codes of `obs`, [E, 2 · latent].
    codes: Tensor,
    /// Sampled δ before clipping to the square, [E, 2], m.
    action: Tensor,
    log_prob: Tensor,
    value: Tensor,
}

/// A rollout, time-major: `[S, E, …]`.
pub(super) struct Rollout {
    inputs: UpdateInputs,
    actions: Tensor,
    log_probs: Tensor,
    /// 0.0 where an episode starts at that step.
    keep: Tensor,
    advantages: Tensor,
    returns: Tensor,
    /// LSTM state before the first step.
    initial: LstmState,
    /// Rewards of the episodes that ended.
    ended: Vec<f64>,
}

/// What the update runs the network on, every step's, `[S · E, …]` (step by step).
enum UpdateInputs {
    /// The observations, when PPO trains the encoders.
    Observations(ObservationBatch),
    /// The frozen encoders' codes, with the observations' robot state and
    /// action mask.
    Codes {
        codes: Tensor,
        state: Tensor,
        feasible: Option<Tensor>,
    },
}

/// Generalised advantage estimation over a time-major [S, E] rollout; an
/// episode's end (success, failure or timeout) stops the bootstrap.
/// Returns (advantages, returns = advantages + values).
pub(super) fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[f32],
    last_value: &[f32],
    envs: usize,
    gamma: f64,
    lambda: f64,
) -> (Vec<f32>, Vec<f32>) {
    let steps = rewards.len() / envs;
    let mut adv = vec![0.0f32; rewards.len()];
    for (e, &last) in last_value.iter().enumerate().take(envs) {
        let mut running = 0.0f64;
        for t in (0..steps).rev() {
            let i = t * envs + e;
            let next_value = if t + 1 == steps {
                last
            } else {
                values[i + envs]
            } as f64;
            let live = 1.0 - dones[i] as f64;
            let delta = rewards[i] as f64 + gamma * next_value * live - values[i] as f64;
            running = delta + gamma * lambda * live * running;
            adv[i] = running as f32;
        }
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn gae_matches_a_hand_computed_rollout() {
        // Two environments, time-major. Env 0 ends at its last step (no
        // bootstrap); env 1 runs on and bootstraps from last_value = 1.
        let rewards = [1.0, 0.0, 0.0, 0.0, 2.0, 0.0];
        let values = [0.5, 0.0, 0.2, 0.0, 0.1, 0.0];
        let dones = [0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let last = [9.0, 1.0];
        let (adv, ret) = gae(&rewards, &values, &dones, &last, 2, 0.9, 0.8);
        // Env 0: δ2 = 2 − 0.1 = 1.9; δ1 = 0.9·0.1 − 0.2 = −0.11, A1 = δ1 + 0.72·1.9;
        // δ0 = 1 + 0.9·0.2 − 0.5 = 0.68, A0 = δ0 + 0.72·A1.
        let a1 = -0.11 + 0.72 * 1.9;
        let a0 = 0.68 + 0.72 * a1;
        // Env 1 (zero rewards and values): A2 = 0.9·1, A1 = 0.72·A2, A0 = 0.72·A1.
        let b2 = 0.9;
        let want = [a0, 0.72 * 0.72 * b2, a1, 0.72 * b2, 1.9, b2];
        for (i, (&a, w)) in adv.iter().zip(want).enumerate() {
            assert!(close(a, w as f32), "advantage {i}: {a} vs {w}");
        }
        for i in 0..6 {
            assert!(close(ret[i], adv[i] + values[i]));
        }
    }
}
