//! Driving many episodes in lockstep, one batched forward pass per policy
//! step, optionally labelled by an expert that may take over.

use anyhow::{anyhow, Context};
use rayon::prelude::*;
use tch::{Kind, Tensor};

use super::config::TakeoverConfig;
use super::store::{PackedObservation, StoredEpisode};
use super::takeover::{Driver, StallWatch};
use crate::config::ExperimentConfig;
use crate::control::{Controller, MpcController};
use crate::env::MapGroup;
use crate::episode::{planner_seed, Episode, Status};
use crate::geometry::Vec2;
use crate::learned::env::{Alternatives, CloningLabel, Labelling, PlanEndRecorder};
use crate::learned::network::{Heads, LstmState, ObservationBatch, PolicyNet};
use crate::observation::PolicyObservation;
use crate::recommender::{PolicyObserver, ViewpointRecommender};
use crate::world::Scene;

/// The expert of an aggregation round: its factory, the label kind, and
/// whether it takes over where the policy stalls.
pub(super) struct Labeller<'f> {
    /// The expert of a map group's episodes.
    pub(super) make:
        &'f (dyn Fn(&MapGroup) -> anyhow::Result<Box<dyn ViewpointRecommender>> + Sync),
    pub(super) labelling: Labelling,
    pub(super) takeover: Option<&'f TakeoverConfig>,
}

/// One episode of [`lockstep`].
pub(super) struct Run<'s> {
    pub(super) episode: Episode<'s>,
    pub(super) mpc: MpcController,
    /// Builds the network's observations.
    observer: PolicyObserver,
    pub(super) reward: f64,
    /// The expert and a shadow MPC that plans for the expert's reference
    /// (for the plan-end label), when the run is labelled.
    pub(super) expert: Option<(Box<dyn ViewpointRecommender>, PlanEndRecorder)>,
    /// The labelled episode so far, observations packed as they come (a
    /// round drives hundreds of episodes at once).
    pub(super) demonstration: Option<StoredEpisode>,
    pub(super) stall: StallWatch,
    /// The expert's label and alternatives of every step so far, for
    /// relabelling the steps that led into a stall.
    pub(super) expert_labels: Vec<([f32; 2], Alternatives)>,
}

impl Run<'_> {
    /// Labels the step the policy is about to take (observation `o`, its
    /// own action `own`, m) by the expert, records it, and returns the
    /// reference to drive to: the policy's, or the expert's where it took over.
    fn labelled_reference(
        &mut self,
        l: &Labeller<'_>,
        o: PolicyObservation,
        own: Vec2,
        driver: Driver,
        scale: f64,
    ) -> anyhow::Result<Vec2> {
        let position = self.episode.state().position;
        let mut reference = position + own;
        let (Some((expert, shadow)), Some(demo)) = (&mut self.expert, &mut self.demonstration)
        else {
            return Ok(reference);
        };
        let takeover = l.takeover;
        let ctx = self.episode.context();
        let expert_reference = self
            .episode
            .clamp_reference(expert.recommend(&ctx).with_context(|| {
                format!(
                    "expert `{}` on {}",
                    expert.name(),
                    self.episode.scene().label
                )
            })?);
        // Only the plan-end label needs the shadow MPC's plan.
        let plan_end = (l.labelling.label == CloningLabel::MpcPlanEnd)
            .then(|| {
                shadow.arm();
                shadow.control(ctx.world, ctx.state, expert_reference, &[]);
                shadow.plan_end
            })
            .flatten();
        let expert_label = l
            .labelling
            .label
            .delta(position, expert_reference, plan_end, scale);
        let alternatives = l
            .labelling
            .alternatives_of(expert.as_ref(), position, scale);
        self.expert_labels
            .push((expert_label, alternatives.clone()));
        demo.observations.push(PackedObservation::new(&o));
        match (takeover, driver) {
            (None, _) => {
                demo.record.labels.push(expert_label);
                demo.record.alternatives.push(alternatives);
                demo.record.expert_labelled.push(true);
            }
            (Some(_), Driver::Policy) => {
                demo.record.labels.push([own.x as f32, own.y as f32]);
                demo.record.alternatives.push(Vec::new());
                demo.record.expert_labelled.push(false);
            }
            (Some(takeover), Driver::Expert { stall_start }) => {
                reference = expert_reference;
                demo.record.labels.push(expert_label);
                demo.record.alternatives.push(alternatives);
                demo.record.expert_labelled.push(true);
                // The steps that drove into the stall are the
                // expert's to label too.
                if stall_start {
                    let n = demo.record.labels.len();
                    let first = n.saturating_sub(takeover.stall_window_steps + 1);
                    for (k, (label, alternatives)) in
                        self.expert_labels[first..n].iter().enumerate()
                    {
                        demo.record.labels[first + k] = *label;
                        demo.record.alternatives[first + k] = alternatives.clone();
                    }
                    demo.record.expert_labelled[first..n].fill(true);
                }
            }
        }
        Ok(reference)
    }
}

/// One batched forward pass of the policy on one observation per
/// environment (without gradients): the batch, its encoders' codes, the
/// heads and the next LSTM state.
pub(super) fn policy_step(
    net: &PolicyNet,
    observations: &[PolicyObservation],
    lstm: &LstmState,
) -> anyhow::Result<(ObservationBatch, Tensor, Heads, LstmState)> {
    let refs: Vec<&PolicyObservation> = observations.iter().collect();
    let obs = ObservationBatch::from_observations(net.shape(), &refs)?;
    tch::no_grad(|| {
        let codes = net.codes(&obs);
        let (heads, next) = net.step_on_codes(&codes, &obs, lstm)?;
        Ok((obs, codes, heads, next))
    })
}

/// Actions [N, 2] as displacements, clamped to the action square of half
/// side `half_extent_m`, m.
pub(super) fn displacements(actions: &Tensor, half_extent_m: f64) -> anyhow::Result<Vec<Vec2>> {
    let flat: Vec<f64> = Vec::<f64>::try_from(
        actions
            .clamp(-half_extent_m, half_extent_m)
            .to_kind(Kind::Double)
            .flatten(0, -1),
    )
    .map_err(|e| anyhow!("reading actions: {e}"))?;
    Ok(flat
        .chunks_exact(2)
        .map(|d| Vec2::new(d[0], d[1]))
        .collect())
}

/// Runs the network's mean action on every scene (under its group's
/// settings), all episodes in lockstep so that each policy step is one
/// batched forward pass. With a labeller,
/// every visited state is also labelled: by the expert, or with takeover
/// by the expert where it drives and by the policy's own action elsewhere.
pub(super) fn lockstep<'s>(
    net: &PolicyNet,
    scenes: &[(&'s Scene, &'s MapGroup)],
    labeller: Option<&Labeller<'_>>,
) -> anyhow::Result<Vec<Run<'s>>> {
    let shape = net.shape();
    let mut runs: Vec<Run<'s>> = scenes
        .iter()
        .map(|&(s, group)| {
            let config: &'s ExperimentConfig = &group.config;
            let mut mpc = MpcController::for_experiment(config)?;
            mpc.reset(&s.world, s.start());
            let expert = match labeller {
                Some(l) => {
                    let mut e = (l.make)(group)?;
                    e.reset(&s.world, planner_seed(s, e.family()))?;
                    let mut shadow = PlanEndRecorder::new(config)?;
                    shadow.reset(&s.world, s.start());
                    Some((e, shadow))
                }
                None => None,
            };
            let mut observer = PolicyObserver::new(shape.extras, shape.action_grid);
            observer.reset(&s.world)?;
            Ok(Run {
                episode: Episode::new(s, config, false),
                mpc,
                observer,
                reward: 0.0,
                demonstration: expert.as_ref().map(|_| StoredEpisode::default()),
                expert,
                stall: StallWatch::default(),
                expert_labels: Vec::new(),
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let n = runs.len() as i64;
    let mut lstm = LstmState::zeros(n, net.config().lstm_hidden);
    let scale = net.action_half_extent_m();
    let takeover = labeller.and_then(|l| l.takeover);
    while runs.iter().any(|r| r.episode.status() == Status::Running) {
        // An ended run's row of the batch is not read, and no row of a
        // forward pass depends on another's values: it repeats a running
        // run's observation instead of building its own (frontier's search
        // for the path channel, every step until the longest run ends).
        let built: Vec<Option<PolicyObservation>> = runs
            .par_iter_mut()
            .map(|r| {
                (r.episode.status() == Status::Running)
                    .then(|| r.observer.observe(&r.episode.context()))
                    .transpose()
            })
            .collect::<anyhow::Result<_>>()?;
        let filler = built
            .iter()
            .flatten()
            .next()
            .cloned()
            .ok_or_else(|| anyhow!("lockstep: no run is running, yet the loop goes on"))?;
        let observations: Vec<PolicyObservation> = built
            .into_iter()
            .map(|o| o.unwrap_or_else(|| filler.clone()))
            .collect();
        let (_, _, heads, next) = policy_step(net, &observations, &lstm)?;
        lstm = next;
        let deltas = displacements(&heads.mode, scale)?;
        runs.par_iter_mut()
            .zip(observations)
            .enumerate()
            .try_for_each(|(i, (r, o))| -> anyhow::Result<()> {
                if r.episode.status() != Status::Running {
                    return Ok(());
                }
                let position = r.episode.state().position;
                let own = deltas[i];
                let driver = match takeover {
                    Some(takeover) => r.stall.driver(takeover, position),
                    None => Driver::Policy,
                };
                let reference = match labeller {
                    Some(l) => r.labelled_reference(l, o, own, driver, scale)?,
                    None => position + own,
                };
                let out = r.episode.advance(reference, &mut r.mpc);
                r.reward += out.reward;
                if let Some(demo) = &mut r.demonstration {
                    demo.record.rewards.push(out.reward as f32);
                    demo.record.succeeded = out.status.succeeded();
                }
                Ok(())
            })?;
    }
    Ok(runs)
}
