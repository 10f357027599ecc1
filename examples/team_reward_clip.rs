//! How much of a team's information the per-step reward clip cuts off:
//! every policy step's information (the mutual information of the union of
//! the robots' views, nats) against `reward.clip_max`, which was set for
//! one robot's view.
//!
//! ```sh
//! cargo run --release --example team_reward_clip -- PLANNER ROBOTS MAPS
//! ```
//!
//! prints the share of policy steps whose reward the clip bounds and the
//! share of the information above the clip, over MAPS maps of each of the
//! paper's obstacle counts (docs/teams.md, "The team's reward").

use anyhow::Context;
use wtln::config::ExperimentConfig;
use wtln::control::Controller;
use wtln::episode::{decide, robot_seed, Episode, Status, TeamTalk};
use wtln::generator;
use wtln::planners::{self, PlannerFiles};
use wtln::recommender::ViewpointRecommender;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: team_reward_clip PLANNER ROBOTS MAPS (e.g. greedy 3 30)";
    let (Some(planner), Some(robots), Some(maps)) = (args.next(), args.next(), args.next()) else {
        anyhow::bail!(usage);
    };
    let robots: usize = robots.parse().context(usage)?;
    let maps: usize = maps.parse().context(usage)?;
    let cfg = ExperimentConfig::default();
    let files = PlannerFiles::built_in()?;
    let reward = &cfg.reward;
    let (mut steps, mut clipped, mut information, mut above) = (0usize, 0usize, 0.0, 0.0);
    for n in 1..=3 {
        for map in 0..maps {
            let scene =
                generator::place_team(&cfg, generator::generate(&cfg, 2022, n, map)?, robots)?;
            let mut recommenders = (0..robots)
                .map(|_| planners::recommender(&planner, &files, &cfg))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let mut controllers = (0..robots)
                .map(|_| planners::controller(wtln::control::names::MPC, &cfg))
                .collect::<anyhow::Result<Vec<_>>>()?;
            for (r, (rec, ctl)) in recommenders.iter_mut().zip(&mut controllers).enumerate() {
                rec.reset(&scene.world, robot_seed(&scene, rec.family(), r))?;
                ctl.reset(&scene.world, &scene.starts[r]);
            }
            let mut episode = Episode::new(&scene, &cfg, false);
            let mut talk = TeamTalk::default();
            while episode.status() == Status::Running {
                let mut team: Vec<&mut dyn ViewpointRecommender> = recommenders
                    .iter_mut()
                    .map(|r| r.as_mut() as &mut dyn ViewpointRecommender)
                    .collect();
                let (intents, _) = decide(&mut episode, &mut team, &mut talk)?;
                let deltas = episode.deltas_to(&intents);
                let mut ctls: Vec<&mut dyn Controller> = controllers
                    .iter_mut()
                    .map(|c| c.as_mut() as &mut dyn Controller)
                    .collect();
                let out = episode.advance_team_by(&deltas, &mut ctls);
                talk.last_step = intents;
                let net = out.information_nats - reward.step_penalty;
                steps += 1;
                information += out.information_nats;
                if net > reward.clip_max {
                    clipped += 1;
                    above += net - reward.clip_max;
                }
            }
        }
    }
    println!(
        "{planner} x{robots}, {maps} maps per count: {:.1} % of {steps} policy steps clipped; {:.1} % of the information ({information:.0} nats) above the clip",
        100.0 * clipped as f64 / steps as f64,
        100.0 * above / information
    );
    Ok(())
}
