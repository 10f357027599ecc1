//! Greedy and MCTS against independent references.

use wtln::cells::CellSet;
use wtln::config::ExperimentConfig;
use wtln::episode::Episode;
use wtln::generator;
use wtln::geometry::Vec2;
use wtln::recommender::greedy::Sampling;
use wtln::recommender::mcts::{backup, uct, Pose};
use wtln::recommender::{
    GreedyConfig, GreedyRecommender, MctsConfig, MctsRecommender, PlanningContext,
    ViewpointRecommender,
};
use wtln::world::World;

/// Visible cells by scanning the whole lattice (independent of the windowed query).
fn brute_visible(world: &World, cfg: &ExperimentConfig, p: Vec2) -> CellSet {
    let mut s = CellSet::EMPTY;
    for c in 0..world.lattice().cells() {
        let q = world.lattice().center(c);
        if world.free_cells().contains(c)
            && (q - p).norm() < cfg.sensor.range_m
            && world.line_of_sight(p, q)
        {
            s.insert(c);
        }
    }
    s
}

fn with_context<T>(obstacles: usize, map: usize, f: impl FnOnce(&PlanningContext<'_>) -> T) -> T {
    let cfg = ExperimentConfig::default();
    let scene = generator::generate(&cfg, 2022, obstacles, map).unwrap();
    let episode = Episode::new(&scene, &cfg, false);
    f(&episode.context())
}

#[test]
fn greedy_returns_the_best_valid_candidate() {
    for map in 0..5 {
        with_context(3, map, |ctx| {
            let mut g = GreedyRecommender::new(GreedyConfig::default());
            g.reset(ctx.world, 17).unwrap();
            let candidates = g.candidates(ctx);
            assert_eq!(candidates.len(), 30);
            let (lo, hi) = ctx.action_square();
            assert!(candidates
                .iter()
                .all(|c| c.x >= lo.x && c.x <= hi.x && c.y >= lo.y && c.y <= hi.y));
            let mut best = (f64::NEG_INFINITY, ctx.state.position);
            for &c in &candidates {
                let valid = ctx.world.edf(c) >= ctx.config.robot.radius_m + 0.1
                    && ctx.world.line_of_sight(ctx.state.position, c);
                if valid {
                    let score = brute_visible(ctx.world, ctx.config, c).sum_over(ctx.information);
                    if score > best.0 {
                        best = (score, c);
                    }
                }
            }
            g.reset(ctx.world, 17).unwrap();
            assert_eq!(g.recommend(ctx).unwrap(), best.1, "map {map}");
        });
    }
}

#[test]
fn uct_and_backup_formulas() {
    assert!(
        (uct(1.0, 2.0, 10.0, 1.0) - (1.0 + 2.0 * (2.0 * 10f64.ln() / 2.0).sqrt())).abs() < 1e-12
    );
    assert_eq!(
        uct(5.0, 0.0, 10.0, 1.0),
        f64::INFINITY,
        "unvisited children first"
    );
    let (mean, visits) = backup(2.0, 3.0, 5.0, 0.99);
    assert!((mean - (0.99 * 2.0 * 3.0 + 5.0) / 4.0).abs() < 1e-12);
    assert!((visits - 3.97).abs() < 1e-12);
    // A hand-built two-child tree: after backing up rewards 1 and 3 into
    // fresh children, the better child wins selection once both are visited.
    let (m1, n1) = backup(0.0, 0.0, 1.0, 0.99);
    let (m2, n2) = backup(0.0, 0.0, 3.0, 0.99);
    let parent = 2.0;
    assert!(uct(m2, n2, parent, 1.0) > uct(m1, n1, parent, 1.0));
}

/// End pose of a primitive from `from`, or None when a moving sub-step is infeasible.
fn integrate(
    world: &World,
    cfg: &ExperimentConfig,
    m: &MctsConfig,
    from: Pose,
    v: f64,
    w: f64,
) -> Option<Pose> {
    let mut p = from;
    for _ in 0..12 {
        p.heading += w * m.substep_s;
        p.position += v * m.substep_s * Vec2::new(p.heading.cos(), p.heading.sin());
        if v != 0.0
            && (!world.contains(p.position) || world.edf(p.position) < cfg.viewpoint_min_edf_m())
        {
            return None;
        }
    }
    Some(p)
}

#[test]
fn mcts_with_horizon_one_picks_the_most_informative_primitive() {
    for map in 0..4 {
        with_context(2, map, |ctx| {
            let m = MctsConfig {
                horizon: 1,
                ..MctsConfig::default()
            };
            let start = Pose {
                position: ctx.state.position,
                heading: ctx.state.heading,
            };
            let mut best = (f64::NEG_INFINITY, start.position);
            for &v in &m.speeds_mps {
                for &w in &m.yaw_rates_radps {
                    if let Some(end) = integrate(ctx.world, ctx.config, &m, start, v, w) {
                        let grid = ctx.world.grid();
                        let cell_centre = grid.lattice.center(grid.cell_of(end.position).unwrap());
                        let score = brute_visible(ctx.world, ctx.config, cell_centre)
                            .sum_over(ctx.information);
                        if score > best.0 + 1e-12 {
                            best = (score, end.position);
                        }
                    }
                }
            }
            let mut mcts = MctsRecommender::new(m);
            mcts.reset(ctx.world, 1).unwrap();
            let got = mcts.recommend(ctx).unwrap();
            assert!(
                (got - best.1).norm() < 1e-9,
                "map {map}: {got:?} vs {:?}",
                best.1
            );
        });
    }
}

#[test]
fn mcts_plans_contain_only_feasible_primitives_and_repeat_with_the_seed() {
    with_context(3, 1, |ctx| {
        let m = MctsConfig::default();
        let mut a = MctsRecommender::new(m.clone());
        let mut b = MctsRecommender::new(m.clone());
        a.reset(ctx.world, 5).unwrap();
        b.reset(ctx.world, 5).unwrap();
        assert_eq!(a.recommend(ctx).unwrap(), b.recommend(ctx).unwrap());
        let dist = a.distribution();
        assert!(!dist.is_empty() && dist.len() <= 5);
        assert!((dist.iter().map(|(p, _)| p).sum::<f64>() - 1.0).abs() < 1e-9);
        assert!(
            dist.windows(2).all(|w| w[0].0 >= w[1].0),
            "sorted by μ, p ∝ μ²"
        );
        let start = Pose {
            position: ctx.state.position,
            heading: ctx.state.heading,
        };
        for (_, plan) in dist {
            assert_eq!(plan.len(), m.horizon);
            let mut from = start;
            for &to in plan {
                let stay = (to.position - from.position).norm() < 1e-12
                    && (to.heading - from.heading).abs() < 1e-12;
                let reachable = m.speeds_mps.iter().any(|&v| {
                    m.yaw_rates_radps.iter().any(|&w| {
                        integrate(ctx.world, ctx.config, &m, from, v, w).is_some_and(|e| {
                            (e.position - to.position).norm() < 1e-9
                                && (e.heading - to.heading).abs() < 1e-9
                        })
                    })
                });
                assert!(
                    stay || reachable,
                    "step {from:?} → {to:?} is no feasible primitive"
                );
                from = to;
            }
        }
        for node in a.tree().iter().skip(1) {
            assert!(
                ctx.world.edf(node.pose.position) >= ctx.config.viewpoint_min_edf_m()
                    || node.pose.position == node_parent_position(a.tree(), node)
            );
        }
    });
}

fn node_parent_position(
    tree: &[wtln::recommender::mcts::Node],
    node: &wtln::recommender::mcts::Node,
) -> Vec2 {
    tree[node.parent.unwrap()].pose.position
}

/// Kolmogorov–Smirnov distance between a sample and the uniform law on [lo, hi].
fn ks_uniform(mut sample: Vec<f64>, lo: f64, hi: f64) -> f64 {
    sample.sort_by(f64::total_cmp);
    let n = sample.len() as f64;
    sample
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
            (f - i as f64 / n).abs().max((i as f64 + 1.0) / n - f)
        })
        .fold(0.0, f64::max)
}

#[test]
fn greedy_disc_radius_and_angle_are_uniform_as_in_the_original() {
    with_context(1, 0, |ctx| {
        let cfg = GreedyConfig {
            sampling: Sampling::Disc,
            ..GreedyConfig::default()
        };
        let radius = cfg.disc_radius_m;
        let mut g = GreedyRecommender::new(cfg);
        g.reset(ctx.world, 5).unwrap();
        let p = ctx.state.position;
        let offsets: Vec<Vec2> = (0..100)
            .flat_map(|_| g.candidates(ctx))
            .map(|c| c - p)
            .collect();
        let n = offsets.len() as f64;
        // 1 % critical value of the KS distance; an area-uniform radius
        // (density ∝ r) is 0.25 away from the uniform law.
        let critical = 1.63 / n.sqrt();
        let radii: Vec<f64> = offsets.iter().map(|d| d.norm()).collect();
        assert!(radii.iter().all(|&r| r <= radius + 1e-12));
        let d = ks_uniform(radii, 0.0, radius);
        assert!(d < critical, "radius KS distance {d} ≥ {critical}");
        let angles: Vec<f64> = offsets.iter().map(|d| d.y.atan2(d.x)).collect();
        let d = ks_uniform(angles, -std::f64::consts::PI, std::f64::consts::PI);
        assert!(d < critical, "angle KS distance {d} ≥ {critical}");
    });
}

#[test]
fn mcts_alternatives_weigh_its_root_children_by_visits_and_hold_its_answer() {
    for map in 0..4 {
        with_context(2, map, |ctx| {
            let mut mcts = MctsRecommender::new(MctsConfig::default());
            mcts.reset(ctx.world, 11).unwrap();
            let answer = mcts.recommend(ctx).unwrap();
            let alternatives = mcts.alternatives();
            let tree = mcts.tree();
            assert_eq!(alternatives.len(), tree[0].children.len());
            assert!((alternatives.iter().map(|(w, _)| w).sum::<f64>() - 1.0).abs() < 1e-9);
            // Weights in the proportion of the children's visits.
            let visits: f64 = tree[0].children.clone().map(|j| tree[j].visits).sum();
            for (&(w, _), k) in alternatives.iter().zip(tree[0].children.clone()) {
                assert!((w - tree[k].visits / visits).abs() < 1e-12);
            }
            // The answer is the alternative of the child the best plan starts with.
            assert!(
                alternatives.iter().any(|&(w, p)| w > 0.0 && p == answer),
                "map {map}: {answer:?} not among {alternatives:?}"
            );
            // Greedy has none.
            assert!(GreedyRecommender::new(GreedyConfig::default())
                .alternatives()
                .is_empty());
        });
    }
}
