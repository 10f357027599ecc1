//! `wtln._core`: the batch of exploration environments ([`wtln::env::BatchEnv`])
//! for Python. Stepping releases the GIL and runs on the batch's own rayon
//! threads, writing straight into the caller's numpy arrays. The gymnasium
//! classes around it live in `wtln/envs.py`.
//!
//! No Rust panic crosses into Python: every method runs under
//! `catch_unwind` and a panic becomes a `RuntimeError` with its message;
//! bad options become `ValueError`s naming the option.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyReadwriteArray1, PyReadwriteArray2, PyReadwriteArrayDyn,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use wtln::config::Scenario;
use wtln::env::{
    ActionForm, Actions, BatchEnv, BatchOptions, ExpertFactory, ObservationBuffers, StepResult,
};
use wtln::maps::MapSource;
use wtln::observation::{ActionGrid, MapExtras, MapFrame, MapLayout};
use wtln::planners::PlannerFiles;

/// Runs `f`, turning an error into a `ValueError` and a panic into a `RuntimeError`.
fn guarded<T>(f: impl FnOnce() -> anyhow::Result<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(PyValueError::new_err(format!("{e:#}"))),
        Err(panic) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!(
                "internal error in the Rust environment (please report): {message}"
            )))
        }
    }
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A batch of environments (see `wtln.envs` for the gymnasium classes).
#[pyclass(module = "wtln._core")]
struct VecCore {
    // A Mutex: pyo3 classes must be shareable between threads, and the
    // experts inside may only be sent, not shared.
    batch: Mutex<BatchEnv>,
}

impl VecCore {
    fn batch(&self) -> PyResult<MutexGuard<'_, BatchEnv>> {
        self.batch.lock().map_err(|_| {
            PyRuntimeError::new_err("the environment was poisoned by an earlier panic")
        })
    }
}

/// The observation arrays a step writes into.
type Buffers<'py> = (
    PyReadwriteArrayDyn<'py, f32>,
    PyReadwriteArrayDyn<'py, f32>,
    PyReadwriteArray2<'py, f32>,
    PyReadwriteArray2<'py, f32>,
);

fn slices<'a>(b: &'a mut Buffers<'_>) -> PyResult<ObservationBuffers<'a>> {
    let (maps, local, state, feasible) = b;
    let not_contiguous =
        |name: &str| value_error(format!("observation array `{name}` is not C-contiguous"));
    Ok(ObservationBuffers {
        maps: maps.as_slice_mut().map_err(|_| not_contiguous("maps"))?,
        local: local.as_slice_mut().map_err(|_| not_contiguous("local"))?,
        state: state.as_slice_mut().map_err(|_| not_contiguous("state"))?,
        feasible: feasible
            .as_slice_mut()
            .map_err(|_| not_contiguous("feasible"))?,
    })
}

/// The shapes `VecCore.sizes` hands to Python: maps (C, S, S), local grid
/// (L, L), state length, feasibility length, action half extent (m).
type Sizes = ((usize, usize, usize), (usize, usize), usize, usize, f64);

#[pymethods]
impl VecCore {
    #[new]
    #[pyo3(signature = (num_envs, threads, scenario, planners_dir, obstacles, map_seed, map_count, action, grid_points_per_side, map_frame, obstacle_map, planner_name, record_frames, robots=1, map_file=None, comms=None, context_cells=None, frontier_path=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        threads: usize,
        scenario: Option<PathBuf>,
        planners_dir: Option<PathBuf>,
        obstacles: Option<Vec<usize>>,
        map_seed: u64,
        map_count: usize,
        action: &str,
        grid_points_per_side: usize,
        map_frame: &str,
        obstacle_map: bool,
        planner_name: String,
        record_frames: bool,
        robots: usize,
        map_file: Option<PathBuf>,
        comms: Option<String>,
        context_cells: Option<usize>,
        frontier_path: bool,
    ) -> PyResult<Self> {
        let scenario = match (&scenario, &map_file) {
            (Some(path), _) => {
                Scenario::load(path).map_err(|e| value_error(format!("scenario: {e}")))?
            }
            // A ROS map takes the buildings' settings, as `wtln episode --map` does.
            (None, Some(map)) if wtln::maps::is_occupancy_map(map) => {
                wtln::config::scenario_or_buildings(None)
                    .map_err(|e| value_error(format!("scenario: {e:#}")))?
            }
            (None, _) => Scenario::default(),
        };
        let source = match &map_file {
            Some(path) => {
                if obstacles.is_some() {
                    return Err(value_error(
                        "obstacles: a map file has no random boxes; leave `obstacles` out with `map`",
                    ));
                }
                MapSource::file(path).map_err(|e| value_error(format!("map: {e:#}")))?
            }
            None => MapSource::Random,
        };
        let obstacles = match &source {
            MapSource::Random => obstacles,
            _ => Some(vec![0]),
        };
        let files = PlannerFiles::dir_or_built_in(planners_dir.as_deref())
            .map_err(|e| value_error(format!("planners_dir: {e:#}")))?;
        let actions = match action {
            "delta" => ActionForm::Delta,
            "grid" => ActionForm::Grid(ActionGrid {
                points_per_side: grid_points_per_side,
            }),
            other => {
                return Err(value_error(format!(
                    "action: `{other}` is not an action form; use \"delta\" (δ in metres) or \"grid\" (a point index)"
                )))
            }
        };
        let frame = match map_frame {
            "world" => MapFrame::World,
            "robot" => MapFrame::Robot,
            other => {
                return Err(value_error(format!(
                    "map_frame: `{other}` is not a frame; use \"world\" or \"robot\""
                )))
            }
        };
        let options = BatchOptions {
            obstacle_counts: obstacles.unwrap_or_else(|| scenario.obstacle_counts.clone()),
            map_seed,
            map_count,
            actions,
            layout: MapLayout {
                frame,
                obstacle_channel: obstacle_map,
                extras: MapExtras {
                    context_factor: context_cells,
                    frontier_path,
                },
            },
            planner_name,
            record_frames,
            robots,
            source,
        };
        let experiment = match &comms {
            Some(channel) => wtln::planners::with_channel(&scenario.experiment, channel)
                .map_err(|e| value_error(format!("comms: {e:#}")))?,
            None => scenario.experiment,
        };
        let config = Arc::new(experiment);
        let experts = Arc::clone(&config);
        let make_expert: ExpertFactory =
            Box::new(move |name| wtln::planners::recommender(name, &files, &experts));
        let batch = py.detach(|| {
            guarded(|| BatchEnv::new(config, make_expert, options, num_envs, threads))
        })?;
        Ok(Self {
            batch: Mutex::new(batch),
        })
    }

    /// ((C, S, S), (L, L), state length, feasibility length, action half extent in m).
    fn sizes(&self) -> PyResult<Sizes> {
        let b = self.batch()?;
        let s = b.sizes();
        Ok((
            (s.maps[0], s.maps[1], s.maps[2]),
            (s.local[0], s.local[1]),
            s.state,
            s.feasible,
            b.config().episode.action_half_extent_m,
        ))
    }

    /// Every agent's pose now, (agents, 3) float64: x, y (m, world frame)
    /// and heading (rad); agent `i · R + r` is robot r of environment i.
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let b = self.batch()?;
        let poses: Vec<Vec<f64>> = b
            .envs()
            .flat_map(|e| {
                (0..e.robots()).map(move |r| {
                    let s = e.episode().state_of(r);
                    vec![s.position.x, s.position.y, s.heading]
                })
            })
            .collect();
        PyArray2::from_vec2(py, &poses).map_err(value_error)
    }

    /// Robot `robot`'s teammates in environment `env` as it knows them,
    /// (R − 1, 3) float64 in team order: x, y (m, world frame) and heading
    /// (rad); under a radio channel, what their latest beacons said.
    fn teammate_poses<'py>(
        &self,
        py: Python<'py>,
        env: usize,
        robot: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let b = self.batch()?;
        let e = b
            .envs()
            .nth(env)
            .ok_or_else(|| value_error(format!("env: no environment {env}")))?;
        if robot >= e.robots() {
            return Err(value_error(format!(
                "robot: the team has {} robots, got {robot}",
                e.robots()
            )));
        }
        let poses: Vec<Vec<f64>> = e
            .known_teammates(robot)
            .iter()
            .map(|s| vec![s.position.x, s.position.y, s.heading])
            .collect();
        if poses.is_empty() {
            return Ok(PyArray2::zeros(py, [0, 3], false));
        }
        PyArray2::from_vec2(py, &poses).map_err(value_error)
    }

    /// Starts a new episode in environment `env` (see `BatchEnv::reset`).
    #[pyo3(signature = (env, seed=None, obstacles=None, map=None))]
    fn reset(
        &self,
        py: Python<'_>,
        env: usize,
        seed: Option<u64>,
        obstacles: Option<usize>,
        map: Option<usize>,
    ) -> PyResult<()> {
        let mut guard = self.batch()?;
        let map_file = !guard.options().source.is_random();
        let chosen = match (obstacles, map) {
            // On a map file, `map` is a draw of the starts and targets.
            (None, Some(k)) if map_file => Some((0, k)),
            (Some(_), _) if map_file => {
                return Err(value_error(
                    "options: a map file has no random boxes; choose a draw with `map` alone",
                ))
            }
            (Some(n), Some(k)) => Some((n, k)),
            (None, None) => None,
            _ => {
                return Err(value_error(
                    "options: give both `obstacles` and `map` to choose a map, or neither",
                ))
            }
        };
        let b: &mut BatchEnv = &mut guard;
        py.detach(|| guarded(|| b.reset(env, seed, chosen)))
    }

    /// Writes every environment's observation into the arrays.
    fn observe(&self, py: Python<'_>, mut buffers: Buffers<'_>) -> PyResult<()> {
        let mut guard = self.batch()?;
        let b: &mut BatchEnv = &mut guard;
        let out = slices(&mut buffers)?;
        py.detach(|| guarded(|| b.write_observations(out)))
    }

    /// One step of every environment with δ actions ((N, 2) float64, m) or
    /// grid indices ((N,) int64); writes rewards, terminations, truncations
    /// and the next observations. Returns the environments whose episode
    /// ended, with their `episodes.csv` row as JSON, and those that were reset.
    #[allow(clippy::type_complexity)]
    fn step(
        &self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut buffers: Buffers<'_>,
    ) -> PyResult<(Vec<(usize, String)>, Vec<usize>)> {
        let mut guard = self.batch()?;
        let b: &mut BatchEnv = &mut guard;
        let results = step_with(py, b, actions)?;
        let (r, te, tr) = (
            rewards.as_slice_mut().map_err(value_error)?,
            terminated.as_slice_mut().map_err(value_error)?,
            truncated.as_slice_mut().map_err(value_error)?,
        );
        if [r.len(), te.len(), tr.len()]
            .iter()
            .any(|&l| l != results.len())
        {
            return Err(value_error(
                "reward/termination arrays do not have num_envs entries",
            ));
        }
        let mut ended = Vec::new();
        let mut reset = Vec::new();
        for (i, s) in results.into_iter().enumerate() {
            r[i] = s.reward;
            te[i] = s.terminated;
            tr[i] = s.truncated;
            if let Some(record) = s.record {
                ended.push((i, serde_json::to_string(&record).map_err(value_error)?));
            }
            if s.reset {
                reset.push(i);
            }
        }
        let out = slices(&mut buffers)?;
        py.detach(|| guarded(|| b.write_observations(out)))?;
        Ok((ended, reset))
    }

    /// Environment `env` now, drawn as a frame of the episode GIFs: (H, W, 3)
    /// uint8. Needs a core made with `record_frames`.
    fn render<'py>(&self, py: Python<'py>, env: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let mut guard = self.batch()?;
        // `&mut`: a shared borrow is not `Send` (the experts are not `Sync`).
        let b: &mut BatchEnv = &mut guard;
        let pixels = py.detach(move || {
            guarded(|| {
                let e = b
                    .envs()
                    .nth(env)
                    .ok_or_else(|| anyhow::anyhow!("environment {env} of {}", b.num_envs()))?;
                let trace = e.episode().trace().ok_or_else(|| {
                    anyhow::anyhow!("this environment was made without render_mode=\"rgb_array\"")
                })?;
                wtln::plots::episode_frame(e.scene(), &b.config().robot, trace, "wtln/Explore-v0")
            })
        })?;
        let (w, h) = wtln::plots::ANIMATION_SIZE;
        PyArray1::from_vec(py, pixels).reshape([h as usize, w as usize, 3])
    }

    /// The δ the built-in planner `name` recommends every agent, (agents, 2) float64, m.
    fn expert<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut guard = self.batch()?;
        let b: &mut BatchEnv = &mut guard;
        let deltas = py.detach(|| guarded(|| b.expert(name)))?;
        PyArray2::from_vec2(py, &deltas.iter().map(|d| d.to_vec()).collect::<Vec<_>>())
            .map_err(value_error)
    }

    /// Steps the batch through `actions` ((T, N) int64 grid indices or (T,
    /// N, 2) float64 δ) entirely in Rust, writing observations after every
    /// step as `step` does, and returns the wall time, s: the Rust side of
    /// the throughput benchmark.
    fn replay(&self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<f64> {
        let mut guard = self.batch()?;
        let b: &mut BatchEnv = &mut guard;
        let s = b.sizes();
        let n = b.num_envs();
        let mut maps = vec![0.0; n * s.maps.iter().product::<usize>()];
        let mut local = vec![0.0; n * s.local.iter().product::<usize>()];
        let mut state = vec![0.0; n * s.state];
        let mut feasible = vec![0.0; n * s.feasible];
        let mut run = |step: &mut (dyn FnMut(&mut BatchEnv, usize) -> anyhow::Result<()>
                                 + Send),
                       steps: usize|
         -> PyResult<f64> {
            py.detach(|| {
                guarded(|| {
                    let started = Instant::now();
                    for t in 0..steps {
                        step(b, t)?;
                        b.write_observations(ObservationBuffers {
                            maps: &mut maps,
                            local: &mut local,
                            state: &mut state,
                            feasible: &mut feasible,
                        })?;
                    }
                    Ok(started.elapsed().as_secs_f64())
                })
            })
        };
        if let Ok(points) = actions.extract::<PyReadonlyArray2<'_, i64>>() {
            let points = points.as_array().to_owned();
            let steps = points.nrows();
            run(
                &mut |b, t| {
                    let row: Vec<i64> = points.row(t).to_vec();
                    b.step(Actions::Points(&row)).map(|_| ())
                },
                steps,
            )
        } else {
            let deltas: PyReadonlyArray3<'_, f64> = actions.extract().map_err(|_| {
                value_error("actions must be a (T, N) int64 or (T, N, 2) float64 array")
            })?;
            let deltas = deltas.as_array().to_owned();
            let steps = deltas.shape()[0];
            run(
                &mut |b, t| {
                    let row: Vec<[f64; 2]> = (0..deltas.shape()[1])
                        .map(|i| [deltas[[t, i, 0]], deltas[[t, i, 1]]])
                        .collect();
                    b.step(Actions::Deltas(&row)).map(|_| ())
                },
                steps,
            )
        }
    }
}

/// Reads the actions array in the batch's action form and steps the batch without the GIL.
fn step_with(
    py: Python<'_>,
    batch: &mut BatchEnv,
    actions: &Bound<'_, PyAny>,
) -> PyResult<Vec<StepResult>> {
    match batch.options().actions {
        ActionForm::Delta => {
            let a: PyReadonlyArray2<'_, f64> = actions.extract().map_err(|_| {
                value_error("actions must be a (num_envs, 2) float64 array of δ in metres")
            })?;
            let a = a.as_array();
            if a.ncols() != 2 {
                return Err(value_error(format!(
                    "actions have {} columns; δ has 2 (x, y in metres)",
                    a.ncols()
                )));
            }
            let deltas: Vec<[f64; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
            py.detach(|| guarded(|| batch.step(Actions::Deltas(&deltas))))
        }
        ActionForm::Grid(_) => {
            let a: PyReadonlyArray1<'_, i64> = actions.extract().map_err(|_| {
                value_error("actions must be a (num_envs,) int64 array of grid point indices")
            })?;
            let points = a.as_array().to_vec();
            py.detach(|| guarded(|| batch.step(Actions::Points(&points))))
        }
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<VecCore>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
