//! Held-out evaluation: the network (mean action) and registered planners
//! on the evaluation maps, and keeping the best weights.

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::lockstep::lockstep;
use super::{Best, Phase, Trainer};
use crate::control;
use crate::env::{MapGroup, MapPool};
use crate::learned::network::{save_weights, PolicyNet};
use crate::planners::{self, PlannerFiles};
use crate::world::Scene;

/// A policy's results on the held-out maps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    pub reward_mean: f64,
    pub failure_pct: f64,
    /// (obstacle count, mean reward, failure %) per count of the recipe's own maps.
    pub per_count: Vec<(usize, f64, f64)>,
    /// (group, mean reward, failure %) per group of the other families.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_family: Vec<(String, f64, f64)>,
}

impl EvalSummary {
    /// From (group index into `pool`, reward, succeeded) of every episode.
    fn of(results: &[(usize, f64, bool)], pool: &MapPool) -> Self {
        let stats = |rs: Vec<&(usize, f64, bool)>| {
            let n = rs.len().max(1) as f64;
            let reward = rs.iter().map(|r| r.1).sum::<f64>() / n;
            let failed = rs.iter().filter(|r| !r.2).count() as f64 / n * 100.0;
            (reward, failed)
        };
        let (reward_mean, failure_pct) = stats(results.iter().collect());
        let of_group = |k: usize| stats(results.iter().filter(|r| r.0 == k).collect());
        let mut per_count = Vec::new();
        let mut per_family = Vec::new();
        for (k, group) in pool.groups.iter().enumerate() {
            let (r, f) = of_group(k);
            match group.family {
                None => per_count.push((group.count, r, f)),
                Some(_) => per_family.push((group.label.clone(), r, f)),
            }
        }
        Self {
            reward_mean,
            failure_pct,
            per_count,
            per_family,
        }
    }
}

impl Trainer<'_> {
    /// Evaluates the current weights; keeps them as the best if they are.
    pub(super) fn evaluate_and_keep(
        &mut self,
        phase: Phase,
        iteration: usize,
    ) -> anyhow::Result<EvalSummary> {
        let started = Instant::now();
        self.progress.doing("held-out evaluation");
        let eval = evaluate_network(&self.net, self.eval_pool)?;
        self.progress.doing("");
        let better = self
            .state
            .best
            .as_ref()
            .is_none_or(|b| eval.reward_mean > b.eval.reward_mean);
        self.progress.say(format!(
            "  held-out: {:.2} reward, {:.1} % failures [{}] (greedy {:.2}, {:.1} %), {:.0} s{}",
            eval.reward_mean,
            eval.failure_pct,
            eval.per_count
                .iter()
                .map(|(n, r, f)| format!("n={n}: {r:.2}/{f:.0} %"))
                .chain(
                    eval.per_family
                        .iter()
                        .map(|(g, r, f)| format!("{g}: {r:.2}/{f:.0} %"))
                )
                .collect::<Vec<_>>()
                .join(", "),
            self.state.greedy_eval.reward_mean,
            self.state.greedy_eval.failure_pct,
            started.elapsed().as_secs_f64(),
            if better { "  [best so far]" } else { "" }
        ));
        if better {
            std::fs::create_dir_all(&self.checkpoint.dir)?;
            save_weights(&self.vs, &self.checkpoint.best_path())?;
            self.state.best = Some(Best {
                phase,
                iteration,
                eval: eval.clone(),
            });
        }
        Ok(eval)
    }
}

/// The network's mean action on every held-out map.
pub fn evaluate_network(net: &PolicyNet, pool: &MapPool) -> anyhow::Result<EvalSummary> {
    let (scenes, groups) = scenes_of(pool);
    let results: Vec<(usize, f64, bool)> = lockstep(net, &scenes, None)?
        .iter()
        .zip(groups)
        .map(|(r, k)| (k, r.reward, r.episode.status().succeeded()))
        .collect();
    Ok(EvalSummary::of(&results, pool))
}

/// Every map of `pool` with its group, and the group's index.
fn scenes_of(pool: &MapPool) -> (Vec<(&Scene, &MapGroup)>, Vec<usize>) {
    pool.groups
        .iter()
        .enumerate()
        .flat_map(|(k, g)| g.scenes.iter().map(move |s| ((&**s, g), k)))
        .unzip()
}

/// Runs a registered planner on every held-out map (in parallel).
pub fn evaluate_planner(
    name: &str,
    files: &PlannerFiles,
    pool: &MapPool,
) -> anyhow::Result<EvalSummary> {
    let (scenes, groups) = scenes_of(pool);
    let results = scenes
        .par_iter()
        .zip(groups)
        .map(|(&(scene, group), k)| {
            let (record, _) = planners::run_episode(
                name,
                control::names::MPC,
                files,
                scene,
                &group.config,
                false,
            )?;
            Ok((k, record.reward, record.outcome.succeeded()))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(EvalSummary::of(&results, pool))
}
