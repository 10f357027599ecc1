//! The learned policy: observation tensors, saving and loading, refusing
//! bad files, and a short end-to-end training run.

use std::path::{Path, PathBuf};

use tch::nn;
use tch::{Device, Kind, Tensor};
use wtln::config::{ExperimentConfig, Scenario};
use wtln::control::MpcController;
use wtln::episode::{Episode, Status};
use wtln::generator;
use wtln::geometry::{ConvexPolygon, Vec2};
use wtln::learned::network::{
    save_weights, ActionHead, MapFrame, NetworkConfig, ObservationBatch, ObservationShape,
    PolicyNet,
};
use wtln::learned::policy::export_torchscript;
use wtln::learned::symmetry::Symmetry;
use wtln::learned::train::{self, TrainConfig, TrainOptions};
use wtln::learned::{LearnedConfig, LearnedRecommender};
use wtln::observation::{ActionGrid, LocalGrid, PolicyObservation};
use wtln::recommender::ViewpointRecommender;
use wtln::robot::RobotState;
use wtln::world::World;

fn config() -> ExperimentConfig {
    ExperimentConfig::default()
}

/// A fresh network with seeded random weights, saved to `dir/name`.
fn saved_network(
    dir: &Path,
    name: &str,
    net_cfg: &NetworkConfig,
    exp: &ExperimentConfig,
    seed: i64,
) -> (nn::VarStore, PolicyNet, PathBuf) {
    tch::manual_seed(seed);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(
        &vs.root(),
        net_cfg,
        ObservationShape::of(exp, net_cfg),
        exp.episode.action_half_extent_m,
    );
    // The actor starts almost at δ = 0; spread its weights so actions differ between observations.
    tch::no_grad(|| {
        for (name, mut t) in vs.variables() {
            if name.starts_with("actor") {
                t.copy_(&(Tensor::randn(t.size(), (Kind::Float, Device::Cpu)) * 0.3));
            }
        }
    });
    let path = dir.join(name);
    save_weights(&vs, &path).unwrap();
    (vs, net, path)
}

/// Observations along an episode of the greedy-free "drive forward" kind:
/// the robot moves, the belief changes, so the LSTM sees varied inputs.
fn episode_observations(exp: &ExperimentConfig, steps: usize) -> Vec<PolicyObservation> {
    let scene = generator::generate(exp, 9001, 2, 0).unwrap();
    let mut mpc = MpcController::for_experiment(exp).unwrap();
    let mut ep = Episode::new(&scene, exp, false);
    let mut out = Vec::new();
    for k in 0..steps {
        let ctx = ep.context();
        out.push(PolicyObservation::new(
            ctx.world,
            &exp.robot,
            ctx.state,
            ctx.belief,
            ctx.local_grid,
        ));
        let a = k as f64 * 0.7;
        let reference = ep.state().position + Vec2::new(3.0 * a.cos(), 3.0 * a.sin());
        if ep.advance(reference, &mut mpc).status != Status::Running {
            break;
        }
    }
    out
}

fn actions(policy: &mut LearnedRecommender, obs: &[PolicyObservation]) -> Vec<Vec2> {
    obs.iter().map(|o| policy.action(o).unwrap()).collect()
}

fn error_of<T>(r: anyhow::Result<T>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => format!("{e:#}"),
    }
}

/// A robot at (−3.4, 6.2) m, heading 0.3 rad, at rest in an empty world,
/// after one measurement: its observation and the belief behind it. Its
/// belief cell is column 6 (x ∈ [−4, −3)), row 16 (y ∈ [6, 7)).
fn sensed_in_empty_world(exp: &ExperimentConfig) -> (PolicyObservation, wtln::belief::BeliefMap) {
    let world = World::new(&exp.world, vec![]);
    let state = RobotState::at_rest(Vec2::new(-3.4, 6.2), 0.3);
    let mut belief = wtln::belief::BeliefMap::prior(400);
    let visible = wtln::sensing::visible_cells(&world, &exp.sensor, state.position);
    belief.update(&world, &exp.sensor, &visible, &[]);
    let grid = LocalGrid::around(&world, &state, &exp.episode);
    let obs = PolicyObservation::new(&world, &exp.robot, &state, &belief, &grid);
    (obs, belief)
}

#[test]
fn observation_tensors_have_the_documented_shapes_and_values() {
    let exp = config();
    let (obs, belief) = sensed_in_empty_world(&exp);
    let batch = ObservationBatch::from_observations(
        ObservationShape::of(&exp, &NetworkConfig::default()),
        &[&obs, &obs],
    )
    .unwrap();
    assert_eq!(batch.maps.size(), [2, 2, 20, 20]);
    assert_eq!(batch.local.size(), [2, 1, 40, 40]);
    assert_eq!(batch.state.size(), [2, 6]);

    // Channel 1 marks exactly the robot's cell: column 6 (x ∈ [−4, −3)), row 16 (y ∈ [6, 7)).
    let position = batch.maps.get(0).get(1);
    assert_eq!(position.sum(Kind::Float).double_value(&[]), 1.0);
    assert_eq!(position.double_value(&[16, 6]), 1.0);
    // Channel 0 is the entropy in bits, cell by cell, row = y, column = x.
    let entropy = belief.entropy_map();
    for (cell, e) in entropy.iter().enumerate() {
        let got = batch
            .maps
            .double_value(&[0, 0, (cell / 20) as i64, (cell % 20) as i64]);
        assert!((got - e).abs() < 1e-6, "cell {cell}: {got} vs {e}");
    }
    assert!(
        entropy.iter().any(|&e| e < 0.99),
        "the measurement lowered some entropy"
    );
    // With `obstacle_map`, channel 2 is the obstacle fraction: here only
    // the 0.2 m walls, in the border cells; channels 0 and 1 are unchanged.
    let with_obstacles = NetworkConfig {
        obstacle_map: true,
        ..NetworkConfig::default()
    };
    let three =
        ObservationBatch::from_observations(ObservationShape::of(&exp, &with_obstacles), &[&obs])
            .unwrap();
    assert_eq!(three.maps.size(), [1, 3, 20, 20]);
    assert!(three
        .maps
        .narrow(1, 0, 2)
        .equal(&batch.maps.narrow(0, 0, 1)));
    let blocked = three.maps.get(0).get(2);
    for row in 0..20i64 {
        for col in 0..20i64 {
            let border = row == 0 || row == 19 || col == 0 || col == 19;
            let corner = (row == 0 || row == 19) && (col == 0 || col == 19);
            let want = match (border, corner) {
                (_, true) => 0.36, // 1 − 0.8²
                (true, false) => 0.2,
                _ => 0.0,
            };
            let got = blocked.double_value(&[row, col]);
            assert!(
                (got - want).abs() < 1e-6,
                "cell ({row}, {col}): {got} vs {want}"
            );
        }
    }
    // Near the top wall (y = 9.8 m, 3.6 m away) the 2 m grid is free; the state is normalised.
    assert_eq!(batch.local.sum(Kind::Float).double_value(&[]), 0.0);
    let s: Vec<f64> = (0..6).map(|i| batch.state.double_value(&[0, i])).collect();
    let expect = [-0.34, 0.62, 0.3f64.cos(), 0.3f64.sin(), 0.0, 0.0];
    for (g, e) in s.iter().zip(expect) {
        assert!((g - e).abs() < 1e-6, "state {s:?}");
    }

    // An observation from a differently sized experiment is refused.
    let mut small = config();
    small.episode.local_grid_cells = 30;
    let (odd, _) = sensed_in_empty_world(&small);
    let err = ObservationBatch::from_observations(
        ObservationShape::of(&exp, &NetworkConfig::default()),
        &[&odd],
    )
    .unwrap_err();
    assert!(format!("{err}").contains("expects"), "{err}");
}

#[test]
fn robot_frame_maps_centre_the_robot_cell() {
    let exp = config();
    // Robot cell: column 6, row 16 (as above).
    let (obs, belief) = sensed_in_empty_world(&exp);
    let net = NetworkConfig {
        map_frame: MapFrame::Robot,
        obstacle_map: true,
        ..NetworkConfig::default()
    };
    let batch =
        ObservationBatch::from_observations(ObservationShape::of(&exp, &net), &[&obs]).unwrap();
    assert_eq!(batch.maps.size(), [1, 3, 39, 39]);
    let maps = batch.maps.get(0);
    // Map cell (a, b) shows world cell (16 + a − 19, 6 + b − 19): the robot's
    // own cell is the centre, and the world covers rows 3..23, columns 13..33.
    let entropy = belief.entropy_map();
    for a in 0..39i64 {
        for b in 0..39i64 {
            let (row, col) = (16 + a - 19, 6 + b - 19);
            let inside = (0..20).contains(&row) && (0..20).contains(&col);
            let (e, mask, blocked) = (
                maps.double_value(&[0, a, b]),
                maps.double_value(&[1, a, b]),
                maps.double_value(&[2, a, b]),
            );
            if inside {
                let cell = (row * 20 + col) as usize;
                assert!(
                    (e - entropy[cell]).abs() < 1e-6,
                    "({a}, {b}): {e} vs {}",
                    entropy[cell]
                );
                assert_eq!(mask, 1.0, "({a}, {b})");
                assert!(blocked < 1.0, "({a}, {b})");
            } else {
                assert_eq!((e, mask, blocked), (0.0, 0.0, 1.0), "({a}, {b})");
            }
        }
    }
    assert!(
        maps.double_value(&[0, 19, 19]) < 0.99,
        "the robot's cell was seen"
    );
    // The local grid and the state do not depend on the frame.
    let world_frame = ObservationBatch::from_observations(
        ObservationShape::of(&exp, &NetworkConfig::default()),
        &[&obs],
    )
    .unwrap();
    assert!(batch.local.equal(&world_frame.local));
    assert!(batch.state.equal(&world_frame.state));
}

/// The observation of a robot in a world with one obstacle and one target,
/// after one measurement, with the whole scene transformed by `g` (positions
/// through `g.vectors`, the reference definition).
fn observed(exp: &ExperimentConfig, net: &NetworkConfig, g: Symmetry) -> ObservationBatch {
    let r = |v: Vec2| {
        let t = g.vectors(&Tensor::from_slice(&[v.x as f32, v.y as f32]).view([1, 2]));
        Vec2::new(t.double_value(&[0, 0]), t.double_value(&[0, 1]))
    };
    // A 5 m × 2 m box; its image under a symmetry that swaps the axes is 2 m
    // × 5 m. Its edges lie on whole metres, so no belief-cell centre is on
    // an edge (where the free-cell test could round either way).
    let swapped = r(Vec2::new(1.0, 0.0)).x == 0.0;
    let (w, h) = if swapped { (2.0, 5.0) } else { (5.0, 2.0) };
    let world = World::new(
        &exp.world,
        vec![ConvexPolygon::rectangle(r(Vec2::new(2.5, -1.0)), w, h, 0.0)],
    );
    let heading = r(Vec2::new(0.4f64.cos(), 0.4f64.sin()));
    let reflected = {
        let (a, b) = (r(Vec2::new(1.0, 0.0)), r(Vec2::new(0.0, 1.0)));
        a.x * b.y - a.y * b.x < 0.0
    };
    let state = RobotState {
        position: r(Vec2::new(1.3, 0.7)),
        heading: heading.y.atan2(heading.x),
        speed: 1.2,
        yaw_rate: if reflected { -0.5 } else { 0.5 },
    };
    let target = r(Vec2::new(2.2, 1.6));
    let mut belief = wtln::belief::BeliefMap::prior(400);
    let visible = wtln::sensing::visible_cells(&world, &exp.sensor, state.position);
    belief.update(&world, &exp.sensor, &visible, &[&target]);
    let grid = LocalGrid::around(&world, &state, &exp.episode);
    let mut obs = PolicyObservation::new(&world, &exp.robot, &state, &belief, &grid);
    if let Some(actions) = net.action_grid() {
        obs.feasible_actions = Some(actions.feasibility(&world, exp, state.position));
    }
    ObservationBatch::from_observations(ObservationShape::of(exp, net), &[&obs]).unwrap()
}

#[test]
fn symmetries_transform_observations_like_the_world() {
    let exp = config();
    // In the robot frame the maps turn about the robot's cell, which the
    // symmetry carries to the transformed robot's cell.
    // With a grid head the action mask turns with the world too.
    let grid = ActionHead::Grid(ActionGrid {
        points_per_side: 17,
    });
    let gaussian = NetworkConfig::default().action_head;
    for (map_frame, action_head) in [
        (MapFrame::World, gaussian),
        (MapFrame::Robot, gaussian),
        (MapFrame::World, grid),
    ] {
        let net = NetworkConfig {
            map_frame,
            action_head,
            ..NetworkConfig::default()
        };
        let plain = observed(&exp, &net, Symmetry::new(0));
        for k in 0..Symmetry::COUNT {
            let g = Symmetry::new(k);
            let expected = observed(&exp, &net, g);
            let maps = (g.maps(&plain.maps) - &expected.maps)
                .abs()
                .max()
                .double_value(&[]);
            assert!(maps < 1e-6, "symmetry {k}: maps differ by {maps}");
            let state = (g.state(&plain.state) - &expected.state)
                .abs()
                .max()
                .double_value(&[]);
            assert!(state < 1e-5, "symmetry {k}: state differs by {state}");
            // Grid cells whose centre lies on an obstacle edge may round either way.
            let differ = (g.local(&plain.local) - &expected.local)
                .abs()
                .sum(Kind::Float)
                .double_value(&[]);
            assert!(
                differ <= 40.0,
                "symmetry {k}: {differ} of 1600 local cells differ"
            );
            assert!(
                expected.local.sum(Kind::Float).double_value(&[]) > 100.0,
                "the box is in view"
            );
            if let (Some(plain), Some(expected)) = (&plain.feasible, &expected.feasible) {
                // Points on the distance field's cell edges may round either way.
                let differ = (g.maps(plain) - expected)
                    .abs()
                    .sum(Kind::Float)
                    .double_value(&[]);
                let infeasible = 289.0 - expected.sum(Kind::Float).double_value(&[]);
                assert!(
                    differ <= 4.0 && infeasible > 40.0,
                    "symmetry {k}: {differ} of 289 action points differ ({infeasible} infeasible)"
                );
            }
        }
    }
}

#[test]
fn saved_weights_load_to_the_same_actions() {
    let dir = tempfile::tempdir().unwrap();
    let exp = config();
    // With the paper's two map channels, with the obstacle map, and in the robot frame.
    for (obstacle_map, map_frame) in [
        (false, MapFrame::World),
        (true, MapFrame::World),
        (false, MapFrame::Robot),
    ] {
        let net_cfg = NetworkConfig {
            obstacle_map,
            map_frame,
            ..NetworkConfig::default()
        };
        let name = format!("policy_{obstacle_map}_{map_frame:?}");
        let (vs, net, path) = saved_network(
            dir.path(),
            &format!("{name}.safetensors"),
            &net_cfg,
            &exp,
            3,
        );
        let obs = episode_observations(&exp, 12);
        assert!(obs.len() >= 10);

        // The in-memory network's steps (as training runs them), with the
        // LSTM state carried: their heads' modes.
        let shape = ObservationShape::of(&exp, &net_cfg);
        let mut state = wtln::learned::network::LstmState::zeros(1, net_cfg.lstm_hidden);
        let direct: Vec<Vec2> = obs
            .iter()
            .map(|o| {
                let b = ObservationBatch::from_observations(shape, &[o]).unwrap();
                let (heads, next) = tch::no_grad(|| net.step(&b, &state)).unwrap();
                state = next;
                Vec2::new(
                    heads.mode.double_value(&[0, 0]),
                    heads.mode.double_value(&[0, 1]),
                )
            })
            .collect();

        let cfg = LearnedConfig {
            network: net_cfg.clone(),
            ..LearnedConfig::default()
        };
        let mut loaded = LearnedRecommender::load(&path, &cfg, &exp).unwrap();
        let first = actions(&mut loaded, &obs);
        // The same to float rounding: acting sums its products in another order.
        for (a, b) in first.iter().zip(&direct) {
            assert!((a - b).norm() < 1e-5, "{a} vs {b}");
        }
        // The LSTM state matters, and reset brings the same sequence back.
        assert!((first[0] - first[1]).norm() > 1e-4);
        loaded.reset_state().unwrap();
        assert_eq!(actions(&mut loaded, &obs), first);
        let mut again = LearnedRecommender::load(&path, &cfg, &exp).unwrap();
        assert_eq!(actions(&mut again, &obs), first);

        // The TorchScript export gives the same actions through the .pt path.
        let pt = dir.path().join(format!("{name}.pt"));
        export_torchscript(&vs, &net, &pt).unwrap();
        let mut script = LearnedRecommender::load(&pt, &cfg, &exp).unwrap();
        for (a, b) in actions(&mut script, &obs).iter().zip(&first) {
            assert!((a - b).norm() < 1e-5, "{a} vs {b}");
        }
    }
}

#[test]
fn bad_policy_files_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let exp = config();
    let cfg = LearnedConfig::default();
    let (_vs, _net, good) = saved_network(
        dir.path(),
        "good.safetensors",
        &NetworkConfig::default(),
        &exp,
        5,
    );
    let bytes = std::fs::read(&good).unwrap();

    let missing = dir.path().join("missing.safetensors");
    let e = error_of(LearnedRecommender::load(&missing, &cfg, &exp));
    assert!(
        e.contains("missing.safetensors") && e.contains("no such file"),
        "{e}"
    );

    let truncated = dir.path().join("truncated.safetensors");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let e = error_of(LearnedRecommender::load(&truncated, &cfg, &exp));
    assert!(e.contains("truncated.safetensors"), "{e}");

    let garbage = dir.path().join("garbage.safetensors");
    std::fs::write(&garbage, b"this is not a tensor file at all, just words").unwrap();
    let e = error_of(LearnedRecommender::load(&garbage, &cfg, &exp));
    assert!(e.contains("garbage.safetensors"), "{e}");

    // Same names, other sizes: a narrower code.
    let narrow = NetworkConfig {
        latent: 32,
        ..NetworkConfig::default()
    };
    let (_v, _n, wrong) = saved_network(dir.path(), "narrow.safetensors", &narrow, &exp, 6);
    let e = error_of(LearnedRecommender::load(&wrong, &cfg, &exp));
    assert!(
        e.contains("narrow.safetensors") && e.contains("shape"),
        "{e}"
    );

    // Weights for the paper's map channels in the world frame, loaded as a
    // network that also sees the obstacle map, or one with robot-frame maps:
    // the error names the option.
    let other_maps = [
        (
            NetworkConfig {
                obstacle_map: true,
                ..NetworkConfig::default()
            },
            "obstacle_map",
        ),
        (
            NetworkConfig {
                map_frame: MapFrame::Robot,
                ..NetworkConfig::default()
            },
            "map_frame",
        ),
    ];
    for (network, option) in other_maps {
        let other = LearnedConfig {
            network,
            ..LearnedConfig::default()
        };
        let e = error_of(LearnedRecommender::load(&good, &other, &exp));
        assert!(
            e.contains("good.safetensors") && e.contains("shape") && e.contains(option),
            "{e}"
        );
    }

    // Weights trained for another observation (a 30 × 30 local grid).
    let mut other = config();
    other.episode.local_grid_cells = 30;
    let (_v, _n, grid30) = saved_network(
        dir.path(),
        "grid30.safetensors",
        &NetworkConfig::default(),
        &other,
        7,
    );
    let e = error_of(LearnedRecommender::load(&grid30, &cfg, &exp));
    assert!(
        e.contains("grid30.safetensors") && e.contains("shape"),
        "{e}"
    );

    // Right shapes, poisoned values.
    let (vs, _n, nan) = saved_network(
        dir.path(),
        "nan.safetensors",
        &NetworkConfig::default(),
        &exp,
        8,
    );
    tch::no_grad(|| {
        let _ = vs.variables()["critic.bias"]
            .shallow_clone()
            .fill_(f64::NAN);
    });
    save_weights(&vs, &nan).unwrap();
    let e = error_of(LearnedRecommender::load(&nan, &cfg, &exp));
    assert!(e.contains("nan.safetensors") && e.contains("NaN"), "{e}");

    // A TorchScript module that is not one, and one with the wrong contract.
    let fake_pt = dir.path().join("fake.pt");
    std::fs::write(&fake_pt, &bytes[..1000]).unwrap();
    let e = error_of(LearnedRecommender::load(&fake_pt, &cfg, &exp));
    assert!(e.contains("fake.pt"), "{e}");
    let wrong_pt = dir.path().join("wrong_contract.pt");
    let x = Tensor::zeros([1, 2, 20, 20], (Kind::Float, Device::Cpu));
    let module =
        tch::CModule::create_by_tracing("Wrong", "forward", &[x], &mut |t: &[Tensor]| {
            vec![t[0].sum(Kind::Float)]
        })
        .unwrap();
    module.save(&wrong_pt).unwrap();
    let e = error_of(LearnedRecommender::load(&wrong_pt, &cfg, &exp));
    assert!(e.contains("wrong_contract.pt"), "{e}");

    let odd = dir.path().join("policy.onnx");
    std::fs::write(&odd, b"x").unwrap();
    let e = error_of(LearnedRecommender::load(&odd, &cfg, &exp));
    assert!(
        e.contains("policy.onnx") && e.contains("unknown kind"),
        "{e}"
    );
}

#[test]
fn the_shipped_recipes_chain_their_stages_into_the_shipped_networks() {
    let stage = |name: &str| TrainConfig::load(&Path::new("planners/learned").join(name)).unwrap();
    let weights = |folder: &str| {
        Some(PathBuf::from(format!(
            "planners/learned/{folder}/policy.safetensors"
        )))
    };
    // The paper's Gaussian head (`learned_paper`): one run at the paper's
    // budget, cloning with DAgger and then PPO, from a fresh network.
    let spec = LearnedConfig::load(Path::new("planners/learned_paper.toml")).unwrap();
    assert_eq!(
        spec.weights,
        Path::new("learned/paper_dagger/policy.safetensors")
    );
    let paper = stage("paper_dagger.toml");
    assert_eq!(paper.initial_weights, None);
    assert!(paper.cloning.dagger_rounds > 0 && paper.ppo.iterations > 0);
    // Its earlier, smaller-budget chain (cloning, PPO, takeover), kept as
    // the record of what a twentieth of the budget gave.
    let (cloning, ppo, takeover) = (
        stage("train.toml"),
        stage("ppo.toml"),
        stage("takeover.toml"),
    );
    assert_eq!(cloning.initial_weights, None);
    assert_eq!(ppo.initial_weights, weights("cloned"));
    assert_eq!(takeover.initial_weights, weights("ppo"));
    assert!(takeover.cloning.takeover.is_some() && takeover.ppo.iterations == 0);
    for recipe in [&paper, &cloning, &ppo, &takeover] {
        assert_eq!(recipe.network, spec.network);
        assert!(recipe.network.action_grid().is_none());
    }
    // The grid head (`learned`): cloning and DAgger, then PPO; the variants
    // (three rounds, alternatives as labels, a takeover stage) share its network.
    let shipped = LearnedConfig::load(Path::new("planners/learned.toml")).unwrap();
    assert_eq!(
        shipped.weights,
        Path::new("learned/grid_ppo_long/iteration1400.safetensors")
    );
    let grid = stage("grid_dagger5.toml");
    assert_eq!(grid.initial_weights, None);
    assert_eq!(grid.cloning.dagger_rounds, 5);
    let grid_ppo = stage("grid_ppo.toml");
    assert_eq!(grid_ppo.initial_weights, weights("grid_dagger5"));
    assert!(grid_ppo.cloning.epochs == 0 && grid_ppo.cloning.dagger_rounds == 0);
    // The long PPO run over several sittings continues stage 2.
    let grid_ppo_long = stage("grid_ppo_long.toml");
    assert_eq!(grid_ppo_long.initial_weights, weights("grid_ppo"));
    assert!(grid_ppo_long.cloning.epochs == 0 && grid_ppo_long.cloning.dagger_rounds == 0);
    let grid_takeover = stage("grid_takeover.toml");
    assert_eq!(grid_takeover.initial_weights, weights("grid"));
    for recipe in [
        &grid,
        &grid_ppo,
        &grid_ppo_long,
        &stage("grid.toml"),
        &stage("grid_alternatives.toml"),
        &grid_takeover,
    ] {
        assert_eq!(recipe.network, shipped.network);
        assert!(recipe.network.action_grid().is_some());
    }
}

/// Writes the scenario and the recipe (its `SCENARIO` replaced by the
/// scenario's path) to `dir`: the options of a run and the scenario's path.
fn short_recipe(dir: &Path, scenario: &str, recipe: &str) -> (TrainOptions, PathBuf) {
    let scenario_path = dir.join("scenario.toml");
    std::fs::write(&scenario_path, scenario).unwrap();
    let opts = TrainOptions {
        config: recipe_file(dir, &scenario_path, "train.toml", recipe),
        out: dir.join("out"),
        checkpoints: dir.join("checkpoint"),
        resume: false,
        sitting_s: None,
        planners_dir: PathBuf::from("planners"),
    };
    (opts, scenario_path)
}

/// Writes recipe `text` as `dir/name`, on the scenario `short_recipe` wrote.
fn recipe_file(dir: &Path, scenario: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(
        &path,
        text.replace("SCENARIO", &scenario.display().to_string()),
    )
    .unwrap();
    path
}

/// [`short_recipe`], trained from scratch.
fn train_short(dir: &Path, scenario: &str, recipe: &str) -> (TrainOptions, PathBuf) {
    let (opts, scenario_path) = short_recipe(dir, scenario, recipe);
    train::run(&opts).unwrap();
    (opts, scenario_path)
}

/// Short episodes keep a run to a few hundred policy steps.
const SHORT_SCENARIO: &str =
    "name = \"short\"\nseed = 1\nmaps_per_count = 1\nobstacle_counts = [1, 2]\n[episode]\nt_max_s = 12.0\n";

const SHORT_RECIPE: &str = r#"scenario = "SCENARIO"
seed = 4
train_maps_per_count = 3
eval_maps_per_count = 1
obstacle_counts = [1, 2]
[cloning]
episodes_per_count = 2
epochs = 2
batch_episodes = 2
dagger_rounds = 1
dagger_episodes_per_count = 1
dagger_epochs = 1
[ppo]
iterations = 3
envs = 2
horizon_steps = 16
minibatches = 2
critic_warmup_iterations = 1
eval_every_iterations = 2
checkpoint_every_iterations = 1
curriculum = [{ from_iteration = 0, obstacles = [1] }, { from_iteration = 2, obstacles = [1, 2] }]
"#;

#[test]
fn a_short_training_run_writes_a_loadable_policy_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    // Short episodes keep the run to a few hundred policy steps.
    let (opts, scenario) = train_short(dir.path(), SHORT_SCENARIO, SHORT_RECIPE);

    let exp = Scenario::load(&scenario).unwrap().experiment;
    let cfg = LearnedConfig::default();
    let mut policy =
        LearnedRecommender::load(&opts.out.join("policy.safetensors"), &cfg, &exp).unwrap();
    let obs = episode_observations(&exp, 3);
    let a = policy.action(&obs[0]).unwrap();
    assert!(a.x.abs() <= 4.0 && a.y.abs() <= 4.0);
    LearnedRecommender::load(&opts.checkpoints.join("weights.safetensors"), &cfg, &exp).unwrap();

    let csv = std::fs::read_to_string(opts.out.join("training.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 2 + 1 + 3, "{csv}");
    assert!(rows[0].starts_with("phase,iteration,policy_steps"));
    assert!(rows.last().unwrap().starts_with("ppo,3,"));
    assert!(
        std::fs::metadata(opts.out.join("training.png"))
            .unwrap()
            .len()
            > 1000
    );
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(opts.out.join("training.json")).unwrap()).unwrap();
    assert!(record["policy_steps"].as_u64().unwrap() > 100);

    // A second fresh start refuses to overwrite the checkpoint; a resume of
    // the finished run has nothing left to do and rewrites the same curve.
    let e = error_of(train::run(&opts));
    assert!(e.contains("--resume"), "{e}");
    train::run(&TrainOptions {
        resume: true,
        ..opts.clone()
    })
    .unwrap();
    assert_eq!(
        std::fs::read_to_string(opts.out.join("training.csv")).unwrap(),
        csv
    );

    // As if interrupted at the end of cloning: the resume collects the
    // aggregation round again from its saved weights, then runs PPO.
    let state_path = opts.checkpoints.join("state.json");
    let mut state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&state_path).unwrap()).unwrap();
    state["phase"] = "cloning".into();
    state["cloning_epochs_done"] = 3.into();
    state["ppo_iterations_done"] = 0.into();
    state["rows"].as_array_mut().unwrap().truncate(3);
    std::fs::write(&state_path, serde_json::to_vec(&state).unwrap()).unwrap();
    train::run(&TrainOptions {
        resume: true,
        ..opts.clone()
    })
    .unwrap();
    let resumed = std::fs::read_to_string(opts.out.join("training.csv")).unwrap();
    let phases: Vec<&str> = resumed
        .lines()
        .skip(1)
        .map(|l| &l[..l.find(',').unwrap() + 2])
        .collect();
    assert_eq!(
        phases,
        [
            "cloning,1",
            "cloning,2",
            "cloning,3",
            "ppo,1",
            "ppo,2",
            "ppo,3"
        ]
    );

    // A further stage starting from the written policy: its recipe is the
    // first one edited by `edit`, with `initial` as the start.
    let stage = |initial: &std::path::Path, name: &str, edit: &dyn Fn(String) -> String| {
        let recipe = dir.path().join(format!("{name}.toml"));
        let text = std::fs::read_to_string(&opts.config).unwrap().replacen(
            "seed = 4\n",
            &format!("seed = 4\ninitial_weights = \"{}\"\n", initial.display()),
            1,
        );
        std::fs::write(&recipe, edit(text)).unwrap();
        TrainOptions {
            config: recipe,
            out: dir.path().join(name),
            checkpoints: dir.path().join(format!("{name}-checkpoint")),
            resume: false,
            sitting_s: None,
            planners_dir: PathBuf::from("planners"),
        }
    };
    let written = opts.out.join("policy.safetensors");

    // A PPO-only stage; a missing start file is refused naming it.
    let ppo_only = |text: String| {
        text.replace("epochs = 2\n", "epochs = 0\n")
            .replace("dagger_rounds = 1\n", "dagger_rounds = 0\n")
    };
    let missing = dir.path().join("no-such.safetensors");
    let e = error_of(train::run(&stage(&missing, "missing", &ppo_only)));
    assert!(e.contains("no-such.safetensors"), "{e}");
    train::run(&stage(&written, "ppo-only", &ppo_only)).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("ppo-only/training.csv")).unwrap();
    let phases: Vec<&str> = csv.lines().skip(1).map(|l| &l[..4]).collect();
    assert_eq!(phases, ["ppo,", "ppo,", "ppo,"], "{csv}");

    // An aggregation stage with expert takeover (a 100 m stall distance:
    // the expert drives every other step), with the revisit trigger too.
    let takeover = stage(&written, "takeover", &|text| {
        text.replace("episodes_per_count = 2\n", "episodes_per_count = 0\n")
            .replace("epochs = 2\n", "epochs = 0\n")
            .replace("iterations = 3\n", "iterations = 0\n")
            + "[cloning.takeover]\nstall_window_steps = 1\nstall_distance_m = 100.0\nexpert_steps = 1\nexpert_weight = 5.0\n"
            + "[cloning.takeover.revisit]\nafter_steps = 2\nwithin_steps = 8\ndistance_m = 0.5\n"
    });
    train::run(&takeover).unwrap();
    LearnedRecommender::load(&takeover.out.join("policy.safetensors"), &cfg, &exp).unwrap();
    let csv = std::fs::read_to_string(takeover.out.join("training.csv")).unwrap();
    let phases: Vec<&str> = csv.lines().skip(1).map(|l| &l[..10]).collect();
    assert_eq!(phases, ["cloning,1,"], "{csv}");

    // A takeover whose expert labels weigh nothing is refused, naming the
    // file and the key.
    let text = std::fs::read_to_string(&takeover.config).unwrap();
    std::fs::write(
        &takeover.config,
        text.replace("expert_weight = 5.0", "expert_weight = 0.0"),
    )
    .unwrap();
    let e = error_of(train::run(&TrainOptions {
        checkpoints: dir.path().join("refused-checkpoint"),
        ..takeover
    }));
    assert!(
        e.contains("takeover.toml") && e.contains("cloning.takeover.expert_weight"),
        "{e}"
    );
}

/// A run split into sittings (`--sitting-s 0`: each ends at the first
/// checkpoint) and resumed each time ends with the same bits as the run
/// made in one go: weights, optimiser state and curve (wall times aside).
/// Through the binary: libtorch's random generator is global to a process,
/// which the other tests share.
#[test]
fn a_run_resumed_across_sittings_is_the_uninterrupted_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = SHORT_RECIPE
        .replace("iterations = 3\n", "iterations = 4\n")
        .replace(
            "checkpoint_every_iterations = 1",
            "checkpoint_every_iterations = 2",
        );
    let (whole, _) = short_recipe(dir.path(), SHORT_SCENARIO, &recipe);
    let split = TrainOptions {
        out: dir.path().join("split"),
        checkpoints: dir.path().join("split-checkpoint"),
        ..whole.clone()
    };
    train_process(&whole, &[]).unwrap();
    let mut sittings = 0;
    while !split.out.join("policy.safetensors").exists() {
        let resume: &[&str] = if sittings > 0 { &["--resume"] } else { &[] };
        let log = train_process(&split, &[&["--sitting-s", "0"], resume].concat()).unwrap();
        sittings += 1;
        assert!(sittings <= 5, "more sittings than checkpoints: {log}");
    }
    // One per cloning epoch (2 + 1 aggregation epoch), one per PPO checkpoint.
    assert_eq!(sittings, 5);
    assert_same_run(&whole, &split, "ppo,4,");
}

/// A recipe with a family of pocket maps (labelled by frontier) and a
/// network grown by the coarse scale and frontier's path from a smaller
/// one's weights: it trains on both families, evaluates each, and resumed
/// across sittings it is the run made in one go, bit for bit.
#[test]
fn a_recipe_with_pocket_maps_grown_from_a_smaller_network_resumes_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (small, _) = short_recipe(dir.path(), SHORT_SCENARIO, SHORT_RECIPE);
    train_process(&small, &[]).unwrap();
    let pockets = dir.path().join("pockets.toml");
    std::fs::write(
        &pockets,
        "name = \"pockets\"\nseed = 1\nmaps_per_count = 1\nobstacle_counts = [0]\n[episode]\nt_max_s = 12.0\n[world.pocket]\n",
    )
    .unwrap();
    let recipe = format!(
        "initial_weights = \"{}\"\ngrow_initial_weights = true\n{}\n[network]\ncontext_cells = 4\nfrontier_path = true\n[[families]]\nname = \"pockets\"\nscenario = \"{}\"\ntrain_map_seed = 5\ntrain_maps = 3\neval_map_seed = 6\neval_maps = 1\nexpert = \"frontier\"\n",
        small.out.join("policy.safetensors").display(),
        SHORT_RECIPE,
        pockets.display()
    );
    let scenario = dir.path().join("scenario.toml");
    let whole = TrainOptions {
        config: recipe_file(dir.path(), &scenario, "families.toml", &recipe),
        out: dir.path().join("whole"),
        checkpoints: dir.path().join("whole-checkpoint"),
        ..small.clone()
    };
    let split = TrainOptions {
        out: dir.path().join("split"),
        checkpoints: dir.path().join("split-checkpoint"),
        ..whole.clone()
    };
    let log = train_process(&whole, &[]).unwrap();
    assert!(
        log.contains("grown at") && log.contains("map_encoder.conv0.weight"),
        "{log}"
    );
    assert!(
        log.contains("pockets n=0: "),
        "the family is evaluated: {log}"
    );
    let state: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(whole.checkpoints.join("state.json")).unwrap(),
    )
    .unwrap();
    let family = &state["best"]["eval"]["per_family"][0];
    assert_eq!(family[0], "pockets n=0", "{state}");
    let mut sittings = 0;
    while !split.out.join("policy.safetensors").exists() {
        let resume: &[&str] = if sittings > 0 { &["--resume"] } else { &[] };
        let log = train_process(&split, &[&["--sitting-s", "0"], resume].concat()).unwrap();
        sittings += 1;
        assert!(sittings <= 8, "more sittings than checkpoints: {log}");
    }
    assert_same_run(&whole, &split, "ppo,3,");
}

/// `ppo.train_encoders = false`: PPO trains the fully connected layers,
/// the LSTM and the heads on the rollout's codes, and leaves both encoders
/// as it found them; the decoders' loss is refused with it.
#[test]
fn ppo_with_frozen_encoders_trains_only_what_follows_them() {
    let dir = tempfile::tempdir().unwrap();
    let cloning_only = SHORT_RECIPE.replace("iterations = 3\n", "iterations = 0\n");
    let (cloned, scenario) = short_recipe(dir.path(), SHORT_SCENARIO, &cloning_only);
    train::run(&cloned).unwrap();
    let start = cloned.checkpoints.join("weights.safetensors");
    let ppo_only = SHORT_RECIPE
        .replace("epochs = 2\n", "epochs = 0\n")
        .replace("dagger_rounds = 1\n", "dagger_rounds = 0\n")
        .replace(
            "[ppo]\n",
            "[ppo]\ntrain_encoders = false\nreconstruction_weight = 0.0\n",
        );
    let recipe = format!("initial_weights = \"{}\"\n{ppo_only}", start.display());
    let frozen = TrainOptions {
        config: recipe_file(dir.path(), &scenario, "frozen.toml", &recipe),
        out: dir.path().join("frozen"),
        checkpoints: dir.path().join("frozen-checkpoint"),
        ..cloned.clone()
    };
    train::run(&frozen).unwrap();
    let read = |path: &Path| -> std::collections::BTreeMap<String, Tensor> {
        Tensor::read_safetensors(path)
            .unwrap()
            .into_iter()
            .collect()
    };
    let (before, after) = (
        read(&start),
        read(&frozen.checkpoints.join("weights.safetensors")),
    );
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>()
    );
    for (name, w) in &before {
        let same = w.equal(&after[name]);
        let encoder = name.starts_with("map_encoder.") || name.starts_with("local_encoder.");
        let decoder = name.contains("decoder.");
        if encoder || decoder {
            assert!(same, "{name} must stay as PPO found it");
        } else if name.starts_with("fc1.")
            || name.starts_with("lstm.")
            || name.starts_with("critic.")
        {
            assert!(!same, "{name} must train");
        }
    }

    let refused = recipe.replace("reconstruction_weight = 0.0", "reconstruction_weight = 0.1");
    let bad = recipe_file(dir.path(), &scenario, "refused.toml", &refused);
    let e = error_of(train::run(&TrainOptions {
        config: bad,
        ..frozen.clone()
    }));
    assert!(
        e.contains("refused.toml")
            && e.contains("ppo.reconstruction_weight")
            && e.contains("train_encoders"),
        "{e}"
    );
}

/// A run still in its cloning stage resumed with a recipe that has one
/// more aggregation round (and the map it needs) ends with the bits of the
/// longer recipe run in one go; any other change to the recipe is refused.
#[test]
fn a_cloning_run_given_another_round_is_the_longer_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let longer = SHORT_RECIPE
        .replace("train_maps_per_count = 3", "train_maps_per_count = 4")
        .replace("dagger_rounds = 1", "dagger_rounds = 2");
    let (whole, scenario) = short_recipe(dir.path(), SHORT_SCENARIO, &longer);
    let recipe = |name: &str, text: &str| recipe_file(dir.path(), &scenario, name, text);
    let split = TrainOptions {
        config: recipe("shorter.toml", SHORT_RECIPE),
        out: dir.path().join("split"),
        checkpoints: dir.path().join("split-checkpoint"),
        ..whole.clone()
    };
    train_process(&whole, &[]).unwrap();
    // The shorter recipe up to its first checkpoint (plain cloning epoch 1).
    train_process(&split, &["--sitting-s", "0"]).unwrap();
    let changed = TrainOptions {
        config: recipe(
            "changed.toml",
            &longer.replace("batch_episodes = 2", "batch_episodes = 1"),
        ),
        ..split.clone()
    };
    let refused = train_process(&changed, &["--resume"]).unwrap_err();
    assert!(refused.contains("different recipe"), "{refused}");
    let extended = TrainOptions {
        config: whole.config.clone(),
        ..split.clone()
    };
    let log = train_process(&extended, &["--resume"]).unwrap();
    assert!(log.contains("2 aggregation rounds instead of 1"), "{log}");
    assert_same_run(&whole, &extended, "ppo,3,");
}

/// `ppo.stop_when_flat_steps`: PPO ends at the first held-out evaluation
/// that no PPO evaluation in that many policy steps improved on (counting
/// from where PPO started), the run being the rule-less run cut there. A
/// checkpoint may take the rule on resume unless the rule would already
/// have ended it.
#[test]
fn ppo_ends_once_the_held_out_reward_is_flat() {
    let dir = tempfile::tempdir().unwrap();
    let without = SHORT_RECIPE
        .replace("iterations = 3\n", "iterations = 8\n")
        .replace("eval_every_iterations = 2", "eval_every_iterations = 1");
    let flat_steps = 64; // two iterations of 2 × 16 steps
    let with = without.replace(
        "eval_every_iterations = 1",
        &format!("eval_every_iterations = 1\nstop_when_flat_steps = {flat_steps}"),
    );
    let (full, scenario) = short_recipe(dir.path(), SHORT_SCENARIO, &without);
    let recipe = |name: &str, text: &str| recipe_file(dir.path(), &scenario, name, text);
    let stopped = TrainOptions {
        config: recipe("with.toml", &with),
        out: dir.path().join("stopped"),
        checkpoints: dir.path().join("stopped-checkpoint"),
        ..full.clone()
    };
    train_process(&full, &[]).unwrap();
    let log = train_process(&stopped, &[]).unwrap();

    // Where the rule ends the full run's curve: the first PPO evaluation
    // at least `flat_steps` after PPO's start or its last new best.
    let curve = |o: &TrainOptions| -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(o.out.join("training.csv")).unwrap();
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let rows = curve(&full);
    let (mut best, mut flat_from, mut end) = (f64::NEG_INFINITY, None, None);
    for (i, r) in rows.iter().enumerate() {
        let steps: u64 = r[2].parse().unwrap();
        if r[0] == "ppo" && flat_from.is_none() {
            flat_from = Some(rows[i - 1][2].parse::<u64>().unwrap());
        }
        let Ok(reward) = r[8].parse::<f64>() else {
            continue;
        };
        if reward > best {
            best = reward;
            if r[0] == "ppo" {
                flat_from = Some(steps);
            }
        } else if flat_from.is_some_and(|from| steps - from >= flat_steps) {
            end = Some(i);
            break;
        }
    }
    let end = end.expect("the recipe's held-out reward is flat somewhere in 8 iterations");
    assert!(end < rows.len() - 1, "the rule must end PPO early");
    assert!(
        log.contains(&format!("PPO ends at iteration {} of 8", rows[end][1])),
        "{log}"
    );
    let cut: Vec<Vec<String>> = curve(&stopped);
    let no_wall = |rows: &[Vec<String>]| -> Vec<Vec<String>> {
        rows.iter().map(|r| r[..r.len() - 1].to_vec()).collect()
    };
    assert_eq!(no_wall(&cut), no_wall(&rows[..=end]));
    assert!(stopped.out.join("policy.safetensors").exists());

    // The finished rule-less run cannot take the rule: it is past the end.
    let refused = train_process(
        &TrainOptions {
            config: stopped.config.clone(),
            ..full.clone()
        },
        &["--resume"],
    )
    .unwrap_err();
    assert!(
        refused.contains("would have ended PPO at iteration"),
        "{refused}"
    );

    // A checkpoint of the rule-less recipe from before the end takes the
    // rule and ends as the run with the rule made in one go.
    let split = TrainOptions {
        out: dir.path().join("split"),
        checkpoints: dir.path().join("split-checkpoint"),
        ..full.clone()
    };
    train_process(&split, &["--sitting-s", "0"]).unwrap();
    let resumed = TrainOptions {
        config: stopped.config.clone(),
        ..split
    };
    let log = train_process(&resumed, &["--resume"]).unwrap();
    assert!(
        log.contains(&format!(
            "PPO now ends once the held-out reward is flat for {flat_steps} policy steps"
        )),
        "{log}"
    );
    assert_same_run(&stopped, &resumed, &format!("ppo,{},", rows[end][1]));
}

/// Runs `wtln train` on `o` with `extra` arguments as its own process
/// (libtorch's random generator is global to a process, which the other
/// tests share): its log, or the log of its failure.
fn train_process(o: &TrainOptions, extra: &[&str]) -> Result<String, String> {
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_wtln"))
        .arg("train")
        .arg("--config")
        .arg(&o.config)
        .arg("--out")
        .arg(&o.out)
        .arg("--checkpoints")
        .arg(&o.checkpoints)
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&run.stderr).to_string();
    if run.status.success() {
        Ok(log)
    } else {
        Err(log)
    }
}

/// The two runs wrote the same curve (wall times aside), ending in a row
/// that starts with `last_row`, and the same policy, weights and optimiser bytes.
fn assert_same_run(a: &TrainOptions, b: &TrainOptions, last_row: &str) {
    let curve = |o: &TrainOptions| -> Vec<String> {
        let text = std::fs::read_to_string(o.out.join("training.csv")).unwrap();
        text.lines()
            .map(|l| l[..l.rfind(',').unwrap()].to_string())
            .collect()
    };
    assert_eq!(curve(a), curve(b));
    assert!(curve(a).last().unwrap().starts_with(last_row));
    for (in_checkpoint, file) in [
        (false, "policy.safetensors"),
        (true, "weights.safetensors"),
        (true, "optimizer.safetensors"),
    ] {
        let bytes = |o: &TrainOptions| {
            let folder = if in_checkpoint {
                &o.checkpoints
            } else {
                &o.out
            };
            std::fs::read(folder.join(file)).unwrap()
        };
        assert!(bytes(a) == bytes(b), "{file} differs");
    }
}

/// `table --planners NAME=FILE`: a policy file is a row of its own, runs
/// exactly like `learned` when it holds the same weights, and is
/// fingerprinted in sweep.json.
#[test]
fn named_policy_files_are_rows_of_their_own() {
    let dir = tempfile::tempdir().unwrap();
    let exp = config();
    let (vs, net, _) = saved_network(
        dir.path(),
        "mine.safetensors",
        &NetworkConfig::default(),
        &exp,
        5,
    );
    let pt = dir.path().join("mine.pt");
    export_torchscript(&vs, &net, &pt).unwrap();
    let out = dir.path().join("sweep");
    let planners = format!(
        "learned,same=planners/learned/grid_ppo_long/iteration1400.safetensors,mine={}",
        pt.display()
    );
    let run = crate::cli::wtln(&crate::cli::table_args("1", "1", &planners, &out));
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut reader = csv::Reader::from_path(out.join("episodes.csv")).unwrap();
    let rows: Vec<wtln::episode::EpisodeRecord> =
        reader.deserialize().map(|r| r.unwrap()).collect();
    let row = |p: &str| rows.iter().find(|r| r.planner == p).unwrap().clone();
    let (learned, same, mine) = (row("learned"), row("same"), row("mine"));
    let comparable = |r: wtln::episode::EpisodeRecord| wtln::episode::EpisodeRecord {
        planner: String::new(),
        runtime_mean_s: 0.0,
        runtime_max_s: 0.0,
        mpc_mean_s: 0.0,
        ..r
    };
    assert_eq!(comparable(same), comparable(learned.clone()));
    assert_ne!(mine.path_length_m, learned.path_length_m);
    let manifest = std::fs::read_to_string(out.join("sweep.json")).unwrap();
    assert!(
        manifest.contains(&format!("\"{}\"", pt.display())),
        "{manifest}"
    );
    assert!(out.join("plots/trajectory_mine_n1_map0.png").exists());
    assert!(out.join("plots/episode_mine_n1_map0.gif").exists());
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(
        table.contains("| mine |") && table.contains("| same |"),
        "{table}"
    );
}

#[test]
fn a_grid_head_trains_through_cloning_and_ppo_and_recommends_only_feasible_viewpoints() {
    let dir = tempfile::tempdir().unwrap();
    let grid = "action_grid = { points_per_side = 9 }";
    let (opts, scenario) = train_short(
        dir.path(),
        "name = \"short\"\nseed = 1\nmaps_per_count = 1\nobstacle_counts = [2]\n[episode]\nt_max_s = 10.0\n",
        &r#"scenario = "SCENARIO"
seed = 5
train_maps_per_count = 3
eval_maps_per_count = 1
obstacle_counts = [2]
[network]
GRID
[cloning]
action_loss = "cross_entropy"
episodes_per_count = 2
epochs = 1
batch_episodes = 2
dagger_rounds = 1
dagger_episodes_per_count = 1
dagger_epochs = 1
[ppo]
iterations = 2
envs = 2
horizon_steps = 8
minibatches = 2
critic_warmup_iterations = 1
eval_every_iterations = 2
checkpoint_every_iterations = 1
curriculum = [{ from_iteration = 0, obstacles = [2] }]
"#
            .replace("GRID", grid),
    );
    let csv = std::fs::read_to_string(opts.out.join("training.csv")).unwrap();
    assert!(csv.lines().last().unwrap().starts_with("ppo,2,"), "{csv}");

    // The weights load only with the grid's [network]; then every
    // recommendation along an episode is the robot's position or a feasible viewpoint.
    let exp = Scenario::load(&scenario).unwrap().experiment;
    let weights = opts.out.join("policy.safetensors");
    let e = error_of(LearnedRecommender::load(
        &weights,
        &LearnedConfig::default(),
        &exp,
    ));
    assert!(e.contains("`actor.") && e.contains("action_grid"), "{e}");
    let toml = dir.path().join("learned.toml");
    std::fs::write(
        &toml,
        format!("weights = \"out/policy.safetensors\"\n[network]\n{grid}\n"),
    )
    .unwrap();
    let mut policy = LearnedRecommender::from_config(&toml, &exp).unwrap();
    let scene = generator::generate(&exp, 9002, 3, 0).unwrap();
    let mut mpc = MpcController::for_experiment(&exp).unwrap();
    let mut ep = Episode::new(&scene, &exp, false);
    let min_edf = exp.robot.radius_m + 0.1;
    let mut moved = 0;
    while ep.status() == Status::Running {
        let ctx = ep.context();
        let here = ctx.state.position;
        let reference = policy.recommend(&ctx).unwrap();
        let delta = reference - here;
        // On the 9 × 9 lattice of 1 m spacing.
        assert!(
            (delta.x - delta.x.round()).abs() < 1e-5 && (delta.y - delta.y.round()).abs() < 1e-5,
            "{delta:?}"
        );
        if delta.norm() > 0.0 {
            moved += 1;
            assert!(
                scene.world.admissible_viewpoint(here, reference, min_edf),
                "{reference:?} from {here:?}"
            );
        }
        ep.advance(reference, &mut mpc);
    }
    assert!(moved > 0);
}
