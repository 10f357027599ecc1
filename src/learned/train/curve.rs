//! The training curve: `training.csv` and `training.png`.

use std::path::Path;

use anyhow::anyhow;
use serde::{Deserialize, Serialize};

use super::eval::EvalSummary;
use super::Phase;
use crate::util::write_atomic;

/// One row of `training.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    /// Cloning (one row per epoch) or PPO (one row per iteration).
    pub phase: Phase,
    /// Epoch or iteration, from 1.
    pub iteration: usize,
    /// Environment policy steps consumed so far (expert steps included).
    pub policy_steps: u64,
    /// Training episodes that ended in this iteration (the demonstrations for cloning).
    pub episodes: usize,
    /// Mean reward of those episodes (sum of normalised step rewards).
    pub mean_episode_reward: Option<f64>,
    /// Cloning: the action loss ([`ActionLoss`]). PPO: the clipped surrogate loss.
    pub actor_loss: f64,
    pub value_loss: f64,
    pub reconstruction_loss: f64,
    /// Mean reward and failure percentage on the held-out maps, when evaluated.
    pub eval_reward: Option<f64>,
    pub eval_failure_pct: Option<f64>,
    /// Wall time since the start of training, s.
    pub wall_s: f64,
}

/// The row at which a PPO stop rule of `flat_steps` policy steps ends a
/// run with this curve, if any: the first PPO evaluation for which no PPO
/// evaluation has beaten the run's best held-out reward (cloning's
/// included) within the last `flat_steps` steps, counted from where PPO
/// started if none has.
pub(super) fn plateau_row(rows: &[CurveRow], flat_steps: u64) -> Option<usize> {
    let mut best = f64::NEG_INFINITY;
    // Policy steps where the flat stretch of PPO began.
    let mut flat_from = None;
    let mut steps_before = 0;
    for (i, row) in rows.iter().enumerate() {
        if row.phase == Phase::Ppo && flat_from.is_none() {
            flat_from = Some(steps_before);
        }
        steps_before = row.policy_steps;
        let Some(reward) = row.eval_reward else {
            continue;
        };
        if reward > best {
            best = reward;
            if row.phase == Phase::Ppo {
                flat_from = Some(row.policy_steps);
            }
        } else if let Some(from) = flat_from {
            if row.policy_steps - from >= flat_steps {
                return Some(i);
            }
        }
    }
    None
}

pub(super) fn write_curve(path: &Path, rows: &[CurveRow]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    write_atomic(path, &bytes)
}

/// The curve: cloning losses by epoch (left) and rewards by policy step
/// (right: training episodes, held-out evaluations, greedy's held-out reward).
pub(super) fn plot_curve(
    path: &Path,
    rows: &[CurveRow],
    greedy: &EvalSummary,
) -> anyhow::Result<()> {
    use plotters::prelude::*;
    crate::plots::register_font();
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let cloning: Vec<&CurveRow> = rows.iter().filter(|r| r.phase == Phase::Cloning).collect();
        // A stage without cloning epochs (PPO alone) gets the reward panel only.
        let right = if cloning.is_empty() {
            root.clone()
        } else {
            let (left, right) = root.split_horizontally(480);
            draw_cloning_losses(&left, &cloning)?;
            right
        };
        draw_rewards(&right, rows, greedy)?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))
}

type Panel<'a> =
    plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'a>, plotters::coord::Shift>;

/// The cloning epochs' losses.
fn draw_cloning_losses(
    area: &Panel<'_>,
    cloning: &[&CurveRow],
) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let max_loss = cloning
        .iter()
        .map(|r| r.actor_loss.max(r.value_loss))
        .fold(1e-3, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption("behaviour cloning", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(
            0f64..(cloning.len().max(1) as f64 + 0.5),
            0f64..max_loss * 1.05,
        )?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("loss (no unit; BCE in nats)")
        // Epochs are whole: a tick between two is left blank, not rounded to a repeat.
        .x_label_formatter(&|x| {
            if (x - x.round()).abs() < 1e-9 {
                format!("{x:.0}")
            } else {
                String::new()
            }
        })
        .draw()?;
    for (name, color, f) in [
        (
            "action",
            BLUE,
            (|r: &CurveRow| r.actor_loss) as fn(&CurveRow) -> f64,
        ),
        ("value (Huber)", RED, |r: &CurveRow| r.value_loss),
        ("reconstruction (BCE)", GREEN, |r: &CurveRow| {
            r.reconstruction_loss
        }),
    ] {
        chart
            .draw_series(LineSeries::new(
                cloning.iter().map(|r| (r.iteration as f64, f(r))),
                color.stroke_width(2),
            ))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Training and held-out episode rewards over the policy steps, with greedy's.
fn draw_rewards(
    area: &Panel<'_>,
    rows: &[CurveRow],
    greedy: &EvalSummary,
) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let ppo: Vec<&CurveRow> = rows.iter().filter(|r| r.phase == Phase::Ppo).collect();
    let end = rows.last().map_or(1, |r| r.policy_steps) as f64;
    let rewards: Vec<f64> = rows
        .iter()
        .flat_map(|r| [r.mean_episode_reward, r.eval_reward])
        .flatten()
        .chain([greedy.reward_mean])
        .collect();
    let lo = rewards
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .min(0.0);
    let hi = rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 1.0;
    let mut chart = ChartBuilder::on(area)
        .caption("episode reward", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..end.max(1.0), lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("policy steps (expert demonstrations included)")
        .y_desc("episode reward (no unit)")
        .x_label_formatter(&|x| crate::plots::short_count(*x))
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            ppo.iter()
                .filter_map(|r| r.mean_episode_reward.map(|v| (r.policy_steps as f64, v))),
            BLUE.mix(0.6).stroke_width(1),
        ))?
        .label("training episodes (sampled actions)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE.stroke_width(2)));
    let evals: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| r.eval_reward.map(|v| (r.policy_steps as f64, v)))
        .collect();
    chart
        .draw_series(LineSeries::new(evals.clone(), RED.stroke_width(2)))?
        .label("held-out maps (deterministic actions)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RED.stroke_width(2)));
    chart.draw_series(evals.iter().map(|&p| Circle::new(p, 4, RED.filled())))?;
    chart
        .draw_series(LineSeries::new(
            [
                (0.0, greedy.reward_mean),
                (end.max(1.0), greedy.reward_mean),
            ],
            BLACK.stroke_width(1),
        ))?
        .label("greedy on the held-out maps")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(1)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row at `policy_steps`, evaluated at `eval_reward` if given.
    fn row(phase: Phase, policy_steps: u64, eval_reward: Option<f64>) -> CurveRow {
        CurveRow {
            phase,
            iteration: 0,
            policy_steps,
            episodes: 0,
            mean_episode_reward: None,
            actor_loss: 0.0,
            value_loss: 0.0,
            reconstruction_loss: 0.0,
            eval_reward,
            eval_failure_pct: eval_reward.map(|_| 0.0),
            wall_s: 0.0,
        }
    }

    #[test]
    fn ppo_is_flat_from_its_last_new_best_or_its_start() {
        use Phase::{Cloning, Ppo};
        // Cloning ends at 1000 steps with the best so far (18.0).
        let mut rows = vec![
            row(Cloning, 500, Some(17.0)),
            row(Cloning, 1000, Some(18.0)),
        ];
        rows.extend([
            row(Ppo, 1100, None),
            row(Ppo, 1200, Some(17.5)), // flat for 200 steps since PPO began
            row(Ppo, 1300, Some(18.5)), // a new best: flat from here
            row(Ppo, 1400, Some(18.5)), // equal is not better: flat for 100
            row(Ppo, 1500, None),
            row(Ppo, 1600, Some(18.4)), // flat for 300
        ]);
        assert_eq!(plateau_row(&rows, 200), Some(3));
        assert_eq!(plateau_row(&rows, 201), Some(7));
        assert_eq!(plateau_row(&rows, 300), Some(7));
        assert_eq!(plateau_row(&rows, 301), None);
        // Cloning alone never ends by the rule.
        assert_eq!(plateau_row(&rows[..2], 1), None);
        // Without cloning, the first evaluation is the best so far.
        let alone = [row(Ppo, 100, Some(1.0)), row(Ppo, 200, Some(0.5))];
        assert_eq!(plateau_row(&alone, 100), Some(1));
        assert_eq!(plateau_row(&alone, 101), None);
    }
}
