//! Teams of robots: robots keep clear of each other, coordination changes
//! what the robots after the first choose, a team of one is the single
//! robot, and bad team settings are refused.

use std::path::Path;

use wtln::config::ExperimentConfig;
use wtln::control::{Controller, MpcController};
use wtln::episode::{decide, Episode, Intent, Status, TeamTalk};
use wtln::generator;
use wtln::geometry::Vec2;
use wtln::recommender::frontier::Assignment;
use wtln::recommender::greedy::Coordination;
use wtln::recommender::{
    DecMctsConfig, DecMctsRecommender, FrontierConfig, FrontierRecommender, GreedyConfig,
    GreedyRecommender, MctsConfig, MctsRecommender, ViewpointRecommender,
};
use wtln::robot::RobotState;
use wtln::world::{Scene, World};

use crate::cli::{err, ok};

/// Two robots in an empty world, `gap_m` apart on the x axis, facing each other.
pub(crate) fn facing_pair(cfg: &ExperimentConfig, gap_m: f64) -> Scene {
    let h = gap_m / 2.0;
    Scene {
        world: World::new(&cfg.world, Vec::new()),
        starts: vec![
            RobotState::at_rest(Vec2::new(-h, 0.0), 0.0),
            RobotState::at_rest(Vec2::new(h, 0.0), std::f64::consts::PI),
        ],
        targets: Vec::new(),
        obstacle_count: 0,
        map_index: 0,
        label: "two robots facing each other".into(),
    }
}

/// Two robots `gap_m` apart under `cfg`, each sent to where the other
/// started, through the other, for 30 policy steps or until the episode
/// ends; asserts that they never collide. Returns the episode's record and
/// whether robot 0 ever heard from robot 1 (`None` without a radio).
pub(crate) fn drive_through_each_other(
    cfg: &ExperimentConfig,
    gap_m: f64,
) -> (wtln::episode::EpisodeRecord, Option<bool>) {
    let scene = facing_pair(cfg, gap_m);
    let mut mpcs: Vec<MpcController> = (0..2)
        .map(|_| MpcController::for_experiment(cfg).unwrap())
        .collect();
    for (c, s) in mpcs.iter_mut().zip(&scene.starts) {
        c.reset(&scene.world, s);
    }
    let mut episode = Episode::new(&scene, cfg, false);
    let goals = [scene.starts[1].position, scene.starts[0].position];
    for _ in 0..30 {
        let mut controllers: Vec<&mut dyn Controller> =
            mpcs.iter_mut().map(|c| c as &mut dyn Controller).collect();
        let out = episode.advance_team(&goals, &mut controllers);
        assert_ne!(out.status, Status::Ended(wtln::episode::Outcome::Collided));
        if out.status != Status::Running {
            break;
        }
    }
    let heard = episode.radio().map(|r| r.heard(0, 1).is_some());
    (episode.record("mpc", &[], Default::default()), heard)
}

#[test]
fn robots_sent_through_each_other_keep_their_distance() {
    let cfg = ExperimentConfig::default();
    let (record, _) = drive_through_each_other(&cfg, 6.0);
    let clearance = record.min_robot_clearance_m.unwrap();
    // The safety margin is 0.05 m; the linearisation may eat a millimetre.
    assert!(clearance >= 0.049, "robots came within {clearance} m");
    let scene = facing_pair(&cfg, 6.0);
    let goals = [scene.starts[1].position, scene.starts[0].position];
    // They did try: without the teammate rows the same drive collides.
    let mut blind: Vec<MpcController> = (0..2)
        .map(|_| MpcController::for_experiment(&cfg).unwrap())
        .collect();
    let mut states = scene.starts.clone();
    let mut closest = f64::INFINITY;
    for _ in 0..150 {
        for r in 0..2 {
            let u = blind[r].control(&scene.world, &states[r], goals[r], &[]);
            states[r] = wtln::robot::step(&cfg.robot, &states[r], u);
        }
        closest = closest.min((states[0].position - states[1].position).norm());
    }
    assert!(
        closest < 2.0 * cfg.robot.radius_m,
        "blind robots kept {closest} m"
    );
}

/// Robot 1's intent on map 3 of 2 obstacles in a team of two, with robot
/// 0 having decided `robot0` at this step (or nothing yet).
fn second_robot_intent(
    recommender: &mut dyn ViewpointRecommender,
    robot0: Option<Intent>,
) -> Intent {
    let cfg = ExperimentConfig::default();
    let single = generator::generate(&cfg, 2022, 2, 3).unwrap();
    let scene = generator::place_team(&cfg, single, 2).unwrap();
    let episode = Episode::new(&scene, &cfg, false);
    recommender.reset(&scene.world, 11).unwrap();
    let decided: Vec<Intent> = robot0.into_iter().collect();
    let teammates = episode.teammates_of(1, &decided, &TeamTalk::default());
    assert_eq!(teammates[0].decided_this_step, robot0.is_some());
    let reference = recommender
        .recommend(&episode.context_of(1, &teammates))
        .unwrap();
    Intent {
        reference,
        goal: recommender.goal(),
    }
}

/// Robot 1 alone, then told that robot 0 took exactly what it wanted (the
/// hardest case for coordination): what the uncoordinated and the
/// coordinated variant choose then.
fn when_robot0_takes_robot1s_choice(
    uncoordinated: &mut dyn ViewpointRecommender,
    coordinated: &mut dyn ViewpointRecommender,
) -> (Intent, Intent, Intent) {
    let alone = second_robot_intent(uncoordinated, None);
    let ignoring = second_robot_intent(uncoordinated, Some(alone));
    let yielding = second_robot_intent(coordinated, Some(alone));
    (alone, ignoring, yielding)
}

#[test]
fn sequential_greedy_leaves_a_viewpoint_taken_by_an_earlier_robot() {
    let greedy = |coordination| {
        GreedyRecommender::new(GreedyConfig {
            coordination,
            ..GreedyConfig::default()
        })
    };
    let (alone, ignoring, yielding) = when_robot0_takes_robot1s_choice(
        &mut greedy(Coordination::None),
        &mut greedy(Coordination::Sequential),
    );
    assert_eq!(
        alone, ignoring,
        "the ablation does not look at its teammates"
    );
    // The cells robot 0 will see are worth nothing: robot 1 looks elsewhere.
    assert!((alone.reference - yielding.reference).norm() > 1.0);
}

#[test]
fn coordinated_frontier_sends_the_second_robot_elsewhere() {
    let frontier = |assignment| {
        FrontierRecommender::new(FrontierConfig {
            assignment,
            ..FrontierConfig::default()
        })
    };
    let (alone, ignoring, yielding) = when_robot0_takes_robot1s_choice(
        &mut frontier(Assignment::None),
        &mut frontier(Assignment::Coordinated),
    );
    assert_eq!(alone, ignoring);
    let (alone, yielding) = (alone.goal.unwrap(), yielding.goal.unwrap());
    // Goals near the one robot 0 took are worth less the nearer they are.
    let range = ExperimentConfig::default().sensor.range_m;
    assert!(
        (alone - yielding).norm() > 0.5 * range,
        "goals {alone:?} and {yielding:?}"
    );
}

#[test]
fn a_team_sweep_reports_what_teams_and_coordination_buy_and_verifies() {
    let tmp = tempfile::tempdir().unwrap();
    let team = tmp.path().join("team");
    let single = tmp.path().join("single");
    let planners = "greedy,greedy:coordination=none";
    let common = [
        "table",
        "--maps",
        "2",
        "--obstacles",
        "1,3",
        "--planners",
        planners,
    ];
    let team_str = team.display().to_string();
    ok(&[
        &common[..],
        &["--robots", "1,2", "--out", &team_str, "--threads", "2"],
    ]
    .concat());
    let table = std::fs::read_to_string(team.join("table.md")).unwrap();
    for wanted in [
        "| greedy ×2 |",
        "## What a team buys",
        "## What coordination buys",
        "between robots",
    ] {
        assert!(table.contains(wanted), "no `{wanted}` in\n{table}");
    }
    assert!(team.join("plots/episode_greedy_r2_n3_map0.gif").is_file());
    // The single robots of the team sweep are the single-robot sweep's rows.
    ok(&[&common[..], &["--out", single.to_str().unwrap()]].concat());
    let rows = |dir: &Path, robots: &str| -> Vec<Vec<String>> {
        let mut r = csv::Reader::from_path(dir.join("episodes.csv")).unwrap();
        let header = r.headers().unwrap().clone();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&i| !header[i].starts_with("runtime") && &header[i] != "mpc_mean_s")
            .collect();
        r.records()
            .map(|row| row.unwrap())
            .filter(|row| &row[1] == robots)
            .map(|row| keep.iter().map(|&i| row[i].to_string()).collect())
            .collect()
    };
    assert_eq!(rows(&team, "1"), rows(&single, "1"));
    assert_eq!(rows(&team, "2").len(), 8);
    // Another team size is another sweep: refused, saying so.
    let e = err(&[&common[..], &["--out", &team_str]].concat());
    assert!(e.contains("team sizes [1, 2] vs [1]"), "{e}");
    let verified = ok(&["verify", &team_str, "--episodes", "4", "--seed", "3"]);
    assert!(verified.contains("every field matches"), "{verified}");
}

/// A scenario file `name` in `dir` of one map per count, with `[team]`
/// holding `team` (which may open `[team.comms]` after it); its path.
pub(crate) fn team_scenario(dir: &Path, name: &str, team: &str) -> String {
    let path = dir.join(name);
    std::fs::write(
        &path,
        format!(
            "name = \"t\"\nseed = 1\nmaps_per_count = 1\nobstacle_counts = [1]\n[team]\n{team}\n"
        ),
    )
    .unwrap();
    path.display().to_string()
}

#[test]
fn bad_team_settings_are_refused_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = |name: &str, team: &str| team_scenario(tmp.path(), name, team);
    let none = scenario("none.toml", "robots = 0");
    let e = err(&["episode", "--planner", "greedy", "--scenario", &none]);
    assert!(e.contains("team.robots") && e.contains("none.toml"), "{e}");
    let e = err(&["episode", "--planner", "greedy", "--robots", "9"]);
    assert!(e.contains("--robots") && e.contains("1 to 8"), "{e}");
    let e = err(&[
        "table",
        "--robots",
        "2,2",
        "--maps",
        "1",
        "--out",
        tmp.path().join("o").to_str().unwrap(),
    ]);
    assert!(e.contains("listed twice"), "{e}");
    let apart = scenario("apart.toml", "start_separation_m = 40.0");
    let e = err(&[
        "episode",
        "--planner",
        "greedy",
        "--robots",
        "2",
        "--scenario",
        &apart,
    ]);
    assert!(
        e.contains("team.start_separation_m") && e.contains("robot 1 of 2"),
        "{e}"
    );
}

/// Robot 0's references over a whole episode of a team of `robots` on map
/// 1 of 2 obstacles, every robot driven by its own `make()`, with `seed`.
fn references_of(
    make: &dyn Fn() -> Box<dyn ViewpointRecommender>,
    robots: usize,
    seed: u64,
) -> Vec<Vec2> {
    let cfg = ExperimentConfig::default();
    let single = generator::generate(&cfg, 2022, 2, 1).unwrap();
    let scene = generator::place_team(&cfg, single, robots).unwrap();
    let mut planners: Vec<Box<dyn ViewpointRecommender>> = (0..robots).map(|_| make()).collect();
    for (r, p) in planners.iter_mut().enumerate() {
        p.reset(&scene.world, seed + r as u64).unwrap();
    }
    let mut mpcs: Vec<MpcController> = (0..robots)
        .map(|_| MpcController::for_experiment(&cfg).unwrap())
        .collect();
    for (c, s) in mpcs.iter_mut().zip(&scene.starts) {
        c.reset(&scene.world, s);
    }
    let mut episode = Episode::new(&scene, &cfg, false);
    let mut talk = TeamTalk::default();
    let mut out = Vec::new();
    while episode.status() == Status::Running && out.len() < 40 {
        let mut team: Vec<&mut dyn ViewpointRecommender> = planners
            .iter_mut()
            .map(|p| p.as_mut() as &mut dyn ViewpointRecommender)
            .collect();
        let (intents, _) = decide(&mut episode, &mut team, &mut talk).unwrap();
        out.push(intents[0].reference);
        let references: Vec<Vec2> = intents.iter().map(|i| i.reference).collect();
        let mut controllers: Vec<&mut dyn Controller> =
            mpcs.iter_mut().map(|c| c as &mut dyn Controller).collect();
        episode.advance_team(&references, &mut controllers);
        talk.last_step = intents;
    }
    out
}

fn dec_mcts(change: impl Fn(&mut DecMctsConfig)) -> Box<dyn ViewpointRecommender> {
    let mut cfg = DecMctsConfig::default();
    change(&mut cfg);
    Box::new(DecMctsRecommender::new(cfg))
}

#[test]
fn dec_mcts_alone_recommends_what_mcts_does() {
    let mcts =
        || Box::new(MctsRecommender::new(MctsConfig::default())) as Box<dyn ViewpointRecommender>;
    let alone = references_of(&mcts, 1, 5);
    assert!(alone.len() > 10);
    for rounds in [1, 3, 4] {
        let dec = move || dec_mcts(|c| c.rounds = rounds);
        assert_eq!(references_of(&dec, 1, 5), alone, "{rounds} rounds");
    }
    // In a team it plans otherwise: it hears its teammates.
    let team_mcts = references_of(&mcts, 3, 5);
    let team_dec = references_of(&|| dec_mcts(|_| ()), 3, 5);
    assert_ne!(team_mcts, team_dec);
}

#[test]
fn dec_mcts_is_deterministic_and_hears_nothing_when_every_message_is_lost() {
    let lossy = || dec_mcts(|c| c.message_loss = 0.5);
    assert_eq!(references_of(&lossy, 3, 9), references_of(&lossy, 3, 9));
    let variational =
        || dec_mcts(|c| c.update = wtln::recommender::dec_mcts::DistributionUpdate::Variational);
    assert_eq!(
        references_of(&variational, 3, 9),
        references_of(&variational, 3, 9)
    );
    // Nothing arrives: every robot is MCTS, on its own seed.
    let deaf = || dec_mcts(|c| c.message_loss = 0.999_999);
    let mcts =
        || Box::new(MctsRecommender::new(MctsConfig::default())) as Box<dyn ViewpointRecommender>;
    assert_eq!(
        references_of(&deaf, 2, 4)[..5],
        references_of(&mcts, 2, 4)[..5]
    );
}

/// A planner's random stream comes from its algorithm, not its row's name:
/// Dec-MCTS with one robot reproduces the committed `mcts` rows of the
/// table's maps field by field (wall times aside).
#[test]
fn dec_mcts_alone_reproduces_the_committed_mcts_rows() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let committed = wtln::sweep::read_episodes(&repo.join("results")).unwrap();
    let manifest = wtln::sweep::read_manifest(&repo.join("results"))
        .unwrap()
        .unwrap();
    let s = &manifest.scenario;
    let files = wtln::planners::PlannerFiles::built_in().unwrap();
    let mut compared = 0;
    for &n in &manifest.obstacle_counts {
        for map in 0..4 {
            let scene = generator::generate(&s.experiment, s.seed, n, map).unwrap();
            let (mut record, _) = wtln::planners::run_episode(
                "dec_mcts",
                wtln::control::names::MPC,
                &files,
                &scene,
                &s.experiment,
                false,
            )
            .unwrap();
            record.planner = "mcts".into();
            let stored = committed
                .iter()
                .find(|r| r.planner == "mcts" && r.robots == 1 && r.obstacles == n && r.map == map)
                .expect("the committed table has every mcts row");
            let differs = wtln::sweep::differing_fields(stored, &record).unwrap();
            assert!(differs.is_empty(), "n = {n}, map {map}: {differs:?}");
            compared += 1;
        }
    }
    assert_eq!(compared, 12);
}
