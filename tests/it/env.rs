//! The environment core (`wtln::env`): the batch behind the Python
//! environments steps the same episodes as `wtln episode`, independently of
//! its thread count, with gymnasium's automatic reset.

use std::sync::Arc;

use wtln::config::{ExperimentConfig, Scenario};
use wtln::env::{ActionForm, Actions, BatchEnv, BatchOptions, ExpertFactory, ObservationBuffers};
use wtln::maps::MapSource;
use wtln::observation::{ActionGrid, MapExtras, MapFrame, MapLayout};
use wtln::planners::{self, PlannerFiles};

fn batch(config: ExperimentConfig, actions: ActionForm, envs: usize, threads: usize) -> BatchEnv {
    let config = Arc::new(config);
    let files = PlannerFiles::built_in().unwrap();
    let experts = Arc::clone(&config);
    let make_expert: ExpertFactory =
        Box::new(move |name| planners::recommender(name, &files, &experts));
    let options = BatchOptions {
        obstacle_counts: vec![1, 2, 3],
        map_seed: 2022,
        map_count: 20,
        actions,
        layout: MapLayout {
            frame: MapFrame::World,
            obstacle_channel: false,
            extras: MapExtras::default(),
        },
        planner_name: "test".into(),
        record_frames: false,
        robots: 1,
        source: MapSource::Random,
    };
    BatchEnv::new(config, make_expert, options, envs, threads).unwrap()
}

/// Observations (maps, local, state, feasible) of every environment.
fn observe(b: &mut BatchEnv) -> [Vec<f32>; 4] {
    let s = b.sizes();
    let n = b.num_envs();
    let mut out = [
        vec![0.0; n * s.maps.iter().product::<usize>()],
        vec![0.0; n * s.local.iter().product::<usize>()],
        vec![0.0; n * s.state],
        vec![0.0; n * s.feasible],
    ];
    let [maps, local, state, feasible] = &mut out;
    b.write_observations(ObservationBuffers {
        maps,
        local,
        state,
        feasible,
    })
    .unwrap();
    out
}

#[test]
fn following_the_expert_repeats_the_planners_episode() {
    let scenario = Scenario::default();
    let mut b = batch(scenario.experiment.clone(), ActionForm::Delta, 1, 1);
    b.reset(0, None, Some((2, 3))).unwrap();
    let record = loop {
        let delta = b.expert("greedy").unwrap();
        let step = b.step(Actions::Deltas(&delta)).unwrap().remove(0);
        if let Some(r) = step.record {
            break r;
        }
    };
    let scene = wtln::generator::generate(&scenario.experiment, scenario.seed, 2, 3).unwrap();
    let files = PlannerFiles::built_in().unwrap();
    let (want, _) =
        planners::run_episode("greedy", "mpc", &files, &scene, &scenario.experiment, false)
            .unwrap();
    assert_eq!(record.map_hash, want.map_hash);
    assert_eq!(
        (
            record.outcome,
            record.reward,
            record.policy_steps,
            record.path_length_m
        ),
        (
            want.outcome,
            want.reward,
            want.policy_steps,
            want.path_length_m
        )
    );
}

#[test]
fn the_thread_count_changes_nothing() {
    let grid = ActionForm::Grid(ActionGrid {
        points_per_side: 17,
    });
    let run = |threads| {
        let mut b = batch(ExperimentConfig::default(), grid, 3, threads);
        let mut seen = vec![observe(&mut b)];
        for t in 0..6 {
            // Some grid points, feasible or not: the MPC keeps the robot safe.
            let points: Vec<i64> = (0..3).map(|i| (37 * (t + i) % 289) as i64).collect();
            b.step(Actions::Points(&points)).unwrap();
            seen.push(observe(&mut b));
        }
        seen
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn an_ended_episode_is_reset_on_the_next_step_and_its_action_ignored() {
    let mut config = ExperimentConfig::default();
    config.episode.t_max_s = 1.0; // two policy steps
    let mut b = batch(config, ActionForm::Delta, 2, 2);
    let stay = [[0.0, 0.0]; 2];
    assert!(b
        .step(Actions::Deltas(&stay))
        .unwrap()
        .iter()
        .all(|s| s.record.is_none()));
    let second = b.step(Actions::Deltas(&stay)).unwrap();
    assert!(second
        .iter()
        .all(|s| s.truncated && !s.terminated && s.record.is_some()));
    let before = observe(&mut b);
    let third = b.step(Actions::Deltas(&[[4.0, 4.0]; 2])).unwrap();
    assert!(third
        .iter()
        .all(|s| s.reset && s.reward == 0.0 && s.record.is_none()));
    // A fresh episode: the robot rests at a start pose, whatever was asked.
    let after = observe(&mut b);
    assert_ne!(before[0], after[0], "the belief maps start over");
    assert!(after[2]
        .chunks(6)
        .all(|state| state[4] == 0.0 && state[5] == 0.0));
}

#[test]
fn bad_actions_are_refused_with_their_reason() {
    let mut b = batch(
        ExperimentConfig::default(),
        ActionForm::Grid(ActionGrid {
            points_per_side: 17,
        }),
        1,
        1,
    );
    let err = b.step(Actions::Points(&[289])).unwrap_err().to_string();
    assert!(err.contains("not a point"), "{err}");
    let err = b
        .step(Actions::Deltas(&[[0.0, 0.0]]))
        .unwrap_err()
        .to_string();
    assert!(err.contains("grid point indices"), "{err}");
    assert!(b
        .expert("oracle")
        .unwrap_err()
        .to_string()
        .contains("unknown planner"));
}
