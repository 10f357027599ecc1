//! One call of each learned recommender (`learned`: the grid head,
//! `learned_paper`: the paper's Gaussian head; observation, both encoders,
//! the LSTM step and the actor), on CPU with the shipped weights and
//! settings, on states part-way through greedy episodes of the table's
//! maps, with warm caches and with caches evicted before each call
//! (`policy_step_cold`, as in a sweep); and its two halves: building the observation
//! (`policy_observation`) and the network on a built one
//! (`policy_network`). Beside them, the floor of a call through libtorch
//! on one core: its matrix products alone, on operands of the same shapes
//! (`policy_products`), and the rate of one large product
//! (`matmul_512`, 512³ multiply-adds). And one call in generated
//! buildings of 20 to 130 m (`policy_scale`): the shipped policy, and the
//! network of the buildings stages (the coarse scale and frontier's path
//! channel, `planners/learned/building_dagger/`), whose observation runs
//! frontier's search.

mod common;

use std::time::Duration;

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};
use tch::{Device, Kind, Tensor};
use wtln::config::{ExperimentConfig, Overrides};
use wtln::control::MpcController;
use wtln::episode::Episode;
use wtln::generator;
use wtln::learned::network::{conv_side, NetworkConfig, ObservationShape};
use wtln::learned::{LearnedConfig, LearnedRecommender};
use wtln::observation::STATE_FEATURES;
use wtln::planners::PlannerFiles;
use wtln::recommender::ViewpointRecommender;
use wtln::world::Scene;

/// More than the last-level cache of the machines seen (32 MiB).
const CACHE_EVICTING_BYTES: usize = 48 << 20;

/// Writes every cache line of `buffer`, evicting what the caches held.
fn evict(buffer: &mut [u8]) {
    for line in buffer.chunks_mut(64) {
        line[0] = line[0].wrapping_add(1);
    }
    black_box(&buffer);
}

fn policy_step(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    let mut mpc = MpcController::for_experiment(&cfg).unwrap();
    let scenes: Vec<Scene> = (1..=3)
        .map(|n| generator::generate(&cfg, 2022, n, 0).unwrap())
        .collect();
    let episodes: Vec<Episode> = scenes
        .iter()
        .map(|s| common::part_way(s, &cfg, 20, &mut mpc))
        .collect();
    let mut k = 0;
    for planner in ["learned", "learned_paper"] {
        let config_file = PlannerFiles::default().path(&format!("{planner}.toml"));
        let mut policy = LearnedRecommender::from_config(&config_file, &cfg).unwrap_or_else(|e| {
            panic!(
                "the shipped policy loads ({}): {e:#}",
                config_file.display()
            )
        });
        let grid = LearnedConfig::load(&config_file)
            .unwrap()
            .network
            .action_grid();
        policy.reset(&scenes[0].world, 0).unwrap();
        let mut call = || {
            k += 1;
            policy
                .recommend(&episodes[k % episodes.len()].context())
                .unwrap()
        };
        c.bench_function(&format!("policy_step/{planner}"), |b| b.iter(&mut call));
        // As in a sweep, where the episode's own work between two calls
        // (five MPC solves, sensing, the belief update) and the other
        // core's episode push the weights out of the caches. Few samples:
        // each eviction takes longer than the call.
        let mut evictor = vec![0u8; CACHE_EVICTING_BYTES];
        let mut cold = c.benchmark_group("policy_step_cold");
        cold.sample_size(20)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2));
        cold.bench_function(planner, |b| {
            b.iter_batched(|| evict(&mut evictor), |_| call(), BatchSize::PerIteration)
        });
        cold.finish();
        c.bench_function(&format!("policy_observation/{planner}"), |b| {
            b.iter(|| {
                k += 1;
                black_box(
                    episodes[k % episodes.len()]
                        .context()
                        .policy_observation(grid.as_ref()),
                )
            })
        });
        let observations: Vec<_> = episodes
            .iter()
            .map(|e| e.context().policy_observation(grid.as_ref()))
            .collect();
        c.bench_function(&format!("policy_network/{planner}"), |b| {
            b.iter(|| {
                k += 1;
                black_box(
                    policy
                        .action(&observations[k % observations.len()])
                        .unwrap(),
                )
            })
        });
    }
}

/// The (rows, inner, columns) of every matrix product of one call of a
/// network of `cfg` on observations of `shape`: per encoder its three
/// convolutions over their patches and its fully connected layer, then the
/// two fully connected layers, the LSTM's gates and the actor.
fn products(cfg: &NetworkConfig, shape: ObservationShape, actor_outputs: i64) -> Vec<[i64; 3]> {
    let mut shapes = Vec::new();
    for (mut channels, mut side) in [(shape.map_channels, shape.map_side), (1, shape.local_side)] {
        for (&out, &k) in cfg.conv_channels.iter().zip(&cfg.conv_kernels) {
            side = conv_side(side, k, cfg.conv_stride);
            shapes.push([side * side, k * k * channels, out]);
            channels = out;
        }
        shapes.push([1, channels * side * side, cfg.latent]);
    }
    shapes.push([1, 2 * cfg.latent + STATE_FEATURES as i64, cfg.hidden[0]]);
    shapes.push([1, cfg.hidden[0], cfg.hidden[1]]);
    shapes.push([1, cfg.hidden[1] + cfg.lstm_hidden, 4 * cfg.lstm_hidden]);
    shapes.push([1, cfg.lstm_hidden, actor_outputs]);
    shapes
}

fn policy_floor(c: &mut Criterion) {
    let exp = ExperimentConfig::default();
    let opts = (Kind::Float, Device::Cpu);
    for planner in ["learned", "learned_paper"] {
        let config_file = PlannerFiles::default().path(&format!("{planner}.toml"));
        let learned = LearnedConfig::load(&config_file).unwrap();
        tch::set_num_threads(learned.torch_threads as i32);
        let cfg = &learned.network;
        // A logit per grid point, or the Gaussian's mean and log-std of δ.
        let actor_outputs = cfg.action_grid().map_or(2 + 2, |g| g.points() as i64);
        let operands: Vec<[Tensor; 3]> =
            products(cfg, ObservationShape::of(&exp, cfg), actor_outputs)
                .into_iter()
                .map(|[m, k, n]| {
                    [
                        Tensor::randn([m, k], opts),
                        Tensor::randn([k, n], opts),
                        Tensor::zeros([m, n], opts),
                    ]
                })
                .collect();
        c.bench_function(&format!("policy_products/{planner}"), |b| {
            b.iter(|| {
                for [left, right, out] in &operands {
                    let _ = left.mm_out(out, right);
                }
            })
        });
    }
    let [a, b_, out] = [[512, 512], [512, 512], [512, 512]].map(|s| Tensor::randn(s, opts));
    c.bench_function("matmul_512", |b| b.iter(|| black_box(a.mm_out(&out, &b_))));
}

/// The buildings stages' network and weights, as `learned.toml` overrides.
const BUILDING_POLICY: &str = "weights=learned/building_dagger/policy.safetensors:network.context_cells=4:network.frontier_path=true";

fn policy_scale(c: &mut Criterion) {
    let config_file = PlannerFiles::default().path("learned.toml");
    for (width_m, height_m) in common::BUILDING_SIZES_M {
        let scenario = common::floorplans_of_size(width_m, height_m);
        let cfg = &scenario.experiment;
        let scenes: Vec<Scene> = (0..3)
            .map(|i| wtln::maps::floorplan_scene(&scenario, i, 1, 0).unwrap())
            .collect();
        let mut mpc = MpcController::for_experiment(cfg).unwrap();
        let episodes: Vec<Episode> = scenes
            .iter()
            .map(|s| common::part_way(s, cfg, 20, &mut mpc))
            .collect();
        for (row, settings) in [
            ("learned", None),
            ("building_dagger", Some(BUILDING_POLICY)),
        ] {
            let overrides = settings.map_or_else(Overrides::none, |s| Overrides::parse(s).unwrap());
            let mut policies: Vec<LearnedRecommender> = scenes
                .iter()
                .map(|s| {
                    let mut p = LearnedRecommender::from_config_with(&config_file, &overrides, cfg)
                        .unwrap_or_else(|e| panic!("{row} loads: {e:#}"));
                    p.reset(&s.world, 0).unwrap();
                    p
                })
                .collect();
            let name = format!("policy_scale/{row}/{width_m}x{height_m}m");
            common::bench_calls(c, &name, &mut policies, &episodes);
        }
    }
}

criterion_group!(benches, policy_step, policy_floor, policy_scale);
criterion_main!(benches);
