//! The Python surface of `hfc_swarm._core`: thin `#[pyclass]` wrappers around [`HuntEnv`],
//! [`PlanEnv`] and [`VecHunt`](crate::vector::VecHunt) that convert numpy arrays in and out. The PettingZoo classes
//! (`hfc_swarm.hunt_v0`, `hfc_swarm.plan_v0`) are Python, on top of these.
//!
//! Invariants: every method returns `PyResult` and maps [`crate::error::EnvError`] to a Python
//! exception, never a panic; array outputs are fresh numpy arrays the caller owns; each state
//! sits behind a `Mutex` (the classes are shared with Python threads), and `VecHunt.step`
//! releases the GIL while it runs, over copies of its inputs.

use crate::error::EnvError;
use crate::hunt::{HuntEnv, PEER_WIDTH, RewardWeights, role_code};
use crate::plan::PlanEnv;
use crate::settings::build_config;
use crate::vector::VecHunt as VecCore;
use crate::{render, settings};
use hfc_core::config::Config;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

/// A float32 array of two dimensions, owned by Python.
type Arr2<'py> = Bound<'py, PyArray2<f32>>;
/// A one-dimensional array, owned by Python.
type Arr1<'py, T> = Bound<'py, PyArray1<T>>;
/// `HuntCore.hfc_commands`: velocities, Dps, role codes.
type Commands<'py> = (Arr2<'py>, Arr2<'py>, Arr1<'py, u8>);
/// `HuntCore.step_dicts`: observations, rewards, terminations, truncations, infos, over.
type StepDicts<'py> = (
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    bool,
);
/// `PlanCore.step`: observations, rewards, truncated.
type PlanStep<'py> = (Arr2<'py>, Arr1<'py, f32>, bool);

fn lock<T>(m: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    m.lock().map_err(|_| {
        EnvError::Internal("an earlier call failed midway; make a new env".into()).into()
    })
}

/// A contiguous float32 array's values, copied.
fn values(a: &PyReadonlyArrayDyn<'_, f32>) -> PyResult<Vec<f32>> {
    match a.as_slice() {
        Ok(s) => Ok(s.to_vec()),
        Err(_) => Ok(a.as_array().iter().copied().collect()),
    }
}

/// A velocity from Python: a float32 array of 2 (the fast path, what the action spaces
/// sample), or any sequence of 2 numbers.
fn velocity_of(v: &Bound<'_, PyAny>) -> Result<(f32, f32), String> {
    if let Ok(a) = v.cast::<PyArray1<f32>>() {
        let a = a.readonly();
        let xy: Vec<f32> = a.as_array().iter().copied().collect();
        return match xy[..] {
            [x, y] => Ok((x, y)),
            _ => Err(format!("{} values", xy.len())),
        };
    }
    match v.extract::<Vec<f64>>() {
        Ok(xy) if xy.len() == 2 => Ok((xy[0] as f32, xy[1] as f32)),
        Ok(xy) => Err(format!("{} values", xy.len())),
        Err(_) => Err(format!("not a sequence of numbers: {v}")),
    }
}

fn config(config: Option<PathBuf>, overrides: &str) -> PyResult<Config> {
    Ok(build_config(config.as_deref(), overrides)?)
}

fn weights(progress: f32, capture: f32, contact: f32) -> RewardWeights {
    RewardWeights {
        progress,
        capture,
        contact,
    }
}

fn obs_array<'py>(
    py: Python<'py>,
    v: Vec<f32>,
    rows: usize,
    d: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    PyArray1::from_vec(py, v).reshape([rows, d])
}

/// The bounds of one hunter's observation (see `hunt`'s module doc): (low, high).
fn hunt_bounds(env: &HuntEnv) -> (Vec<f32>, Vec<f32>) {
    let w = &env.config().world;
    let s = w.max_speed;
    let inf = f32::INFINITY;
    let mut low = vec![0.0, 0.0, -s, -s, -inf, 0.0];
    let mut high = vec![w.width, w.height, s, s, inf, 1.0];
    for _ in 1..env.n_agents() {
        low.extend_from_slice(&[0.0, 0.0, -s, -s, -inf]);
        high.extend_from_slice(&[w.width, w.height, s, s, inf]);
    }
    debug_assert_eq!(PEER_WIDTH, 5);
    low.extend(std::iter::repeat_n(0.0, env.rays()));
    high.extend(std::iter::repeat_n(env.ray_range(), env.rays()));
    (low, high)
}

/// One hunt, hunters driven from Python (`hfc_swarm.hunt_v0` wraps it).
#[pyclass(module = "hfc_swarm._core")]
pub struct HuntCore {
    inner: Mutex<HuntEnv>,
}

#[pymethods]
impl HuntCore {
    #[new]
    #[pyo3(signature = (overrides, config=None, seed=0, reward_progress=1.0, reward_capture=10.0, reward_contact=0.05))]
    fn new(
        overrides: &str,
        config: Option<PathBuf>,
        seed: u64,
        reward_progress: f32,
        reward_capture: f32,
        reward_contact: f32,
    ) -> PyResult<Self> {
        let cfg = self::config(config, overrides)?;
        let w = weights(reward_progress, reward_capture, reward_contact);
        Ok(Self {
            inner: Mutex::new(HuntEnv::new(cfg, w, seed)?),
        })
    }

    /// Restart the hunt of `seed`.
    fn reset(&self, seed: u64) -> PyResult<()> {
        Ok(lock(&self.inner)?.reset(seed)?)
    }

    /// Every hunter's observation, shape (n_agents, obs_dim).
    fn observe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let env = lock(&self.inner)?;
        let (n, d) = (env.n_agents(), env.obs_dim());
        let mut v = vec![0.0; n * d];
        env.observe_into(&mut v);
        obs_array(py, v, n, d)
    }

    /// One tick: `actions` (n_agents, 2) float32 velocities. Returns (obs, team reward,
    /// terminated, truncated).
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, f32, bool, bool)> {
        let a = values(&actions)?;
        let mut env = lock(&self.inner)?;
        let o = env.step(&a)?;
        let (n, d) = (env.n_agents(), env.obs_dim());
        let mut v = vec![0.0; n * d];
        env.observe_into(&mut v);
        Ok((obs_array(py, v, n, d)?, o.reward, o.terminated, o.truncated))
    }

    /// One tick in PettingZoo's form, the dicts built here rather than in Python (the
    /// single-env path's cost; `bench_peers.py` measures it). `actions`: agent name →
    /// velocity (2 values; a missing agent commands zero); `agents`: the names of the live
    /// agents, hunter i first. Returns (observations, rewards, terminations, truncations,
    /// infos, over): per-agent dicts (fresh arrays and empty info dicts) and whether the
    /// episode ended.
    fn step_dicts<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyDict>,
        agents: &Bound<'py, PyList>,
    ) -> PyResult<StepDicts<'py>> {
        let mut env = lock(&self.inner)?;
        let n = env.n_agents();
        let mut act = vec![0.0f32; 2 * n];
        for (i, name) in agents.iter().enumerate().take(n) {
            if let Some(v) = actions.get_item(&name)? {
                let (x, y) = velocity_of(&v).map_err(|why| {
                    pyo3::exceptions::PyValueError::new_err(format!(
                        "action of {name}: {why} (expected 2 float values, a velocity in m/s)"
                    ))
                })?;
                act[2 * i] = x;
                act[2 * i + 1] = y;
            }
        }
        let o = env.step(&act)?;
        let d = env.obs_dim();
        let mut v = vec![0.0; n * d];
        env.observe_into(&mut v);
        drop(env);
        let (obs, rew, term, trunc, info) = (
            PyDict::new(py),
            PyDict::new(py),
            PyDict::new(py),
            PyDict::new(py),
            PyDict::new(py),
        );
        for (row, name) in v.chunks_exact(d).zip(agents.iter()) {
            obs.set_item(&name, PyArray1::from_slice(py, row))?;
            rew.set_item(&name, o.reward)?;
            term.set_item(&name, o.terminated)?;
            trunc.set_item(&name, o.truncated)?;
            info.set_item(&name, PyDict::new(py))?;
        }
        Ok((obs, rew, term, trunc, info, o.terminated || o.truncated))
    }

    /// What the HFC brains command now: (velocities (n, 2), Dps (n, 2), roles (n,) with 0
    /// leader, 1 follower, 2 antagonist, 3 none). Advances the brains by one tick.
    fn hfc_commands<'py>(&self, py: Python<'py>) -> PyResult<Commands<'py>> {
        let cmds = lock(&self.inner)?.hfc_commands();
        let n = cmds.len();
        let vel: Vec<f32> = cmds.iter().flat_map(|c| c.velocity.to_array()).collect();
        let dp: Vec<f32> = cmds.iter().flat_map(|c| c.dp.to_array()).collect();
        let roles: Vec<u8> = cmds.iter().map(|c| role_code(c.role)).collect();
        Ok((
            obs_array(py, vel, n, 2)?,
            obs_array(py, dp, n, 2)?,
            PyArray1::from_vec(py, roles),
        ))
    }

    /// The hunt's result so far as JSON (the keys of `swarm sim --json`).
    fn summary_json(&self) -> PyResult<String> {
        serde_json::to_string(&lock(&self.inner)?.summary())
            .map_err(|e| EnvError::Internal(e.to_string()).into())
    }

    /// The config as JSON.
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(lock(&self.inner)?.config())
            .map_err(|e| EnvError::Internal(e.to_string()).into())
    }

    /// The observation's (low, high) bounds, each (obs_dim,).
    fn obs_bounds<'py>(&self, py: Python<'py>) -> PyResult<(Arr1<'py, f32>, Arr1<'py, f32>)> {
        let (low, high) = hunt_bounds(&*lock(&self.inner)?);
        Ok((PyArray1::from_vec(py, low), PyArray1::from_vec(py, high)))
    }

    /// The target's true position (for evaluation and rendering; not in any observation).
    fn target(&self) -> PyResult<(f32, f32)> {
        let t = lock(&self.inner)?.world().target_position();
        Ok((t.x, t.y))
    }

    /// The world as an RGB image (height, width_px, 3) uint8.
    fn render_rgb<'py>(
        &self,
        py: Python<'py>,
        width_px: usize,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let (img, h) = render::rgb(lock(&self.inner)?.world(), width_px);
        let w = img.len() / (3 * h);
        PyArray1::from_vec(py, img).reshape([h, w, 3])
    }

    /// The world as text, `cols` columns wide.
    fn render_ansi(&self, cols: usize) -> PyResult<String> {
        Ok(render::ansi(lock(&self.inner)?.world(), cols))
    }

    #[getter]
    fn n_agents(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.n_agents())
    }

    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.obs_dim())
    }

    #[getter]
    fn max_speed(&self) -> PyResult<f32> {
        Ok(lock(&self.inner)?.config().world.max_speed)
    }
}

/// The MADDPG planning task (`hfc_swarm.plan_v0` wraps it).
#[pyclass(module = "hfc_swarm._core")]
pub struct PlanCore {
    inner: Mutex<PlanEnv>,
}

#[pymethods]
impl PlanCore {
    #[new]
    #[pyo3(signature = (overrides, config=None, pool_seed=0, seed=0))]
    fn new(overrides: &str, config: Option<PathBuf>, pool_seed: u64, seed: u64) -> PyResult<Self> {
        let cfg = self::config(config, overrides)?;
        Ok(Self {
            inner: Mutex::new(PlanEnv::new(cfg, pool_seed, seed)?),
        })
    }

    /// Start draw `seed` of the pool.
    fn reset(&self, seed: u64) -> PyResult<()> {
        lock(&self.inner)?.reset(seed);
        Ok(())
    }

    /// Every robot's observation (layout v1), shape (n_agents, obs_dim).
    fn observe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut env = lock(&self.inner)?;
        let (n, d) = (env.n_agents(), env.obs_dim());
        let mut v = vec![0.0; n * d];
        env.observe_into(&mut v);
        obs_array(py, v, n, d)
    }

    /// One tick of actor outputs (n_agents, 2) in [-1, 1]. Returns (obs, rewards (n,),
    /// truncated).
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<PlanStep<'py>> {
        let a = values(&actions)?;
        let mut env = lock(&self.inner)?;
        let (rewards, over) = env.step(&a)?;
        let (n, d) = (env.n_agents(), env.obs_dim());
        let mut v = vec![0.0; n * d];
        env.observe_into(&mut v);
        Ok((
            obs_array(py, v, n, d)?,
            PyArray1::from_vec(py, rewards),
            over,
        ))
    }

    /// The configured (default: shipped) policy's actions for `obs` (n_agents, obs_dim).
    fn policy_actions<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let o = values(&obs)?;
        let mut env = lock(&self.inner)?;
        let (n, d) = (env.n_agents(), env.obs_dim());
        if o.len() != n * d {
            return Err(EnvError::Argument(format!(
                "expected observations of shape ({n}, {d}), got {} values",
                o.len()
            ))
            .into());
        }
        let mut out = vec![0.0; n * 2];
        env.policy_actions(&o, &mut out)?;
        obs_array(py, out, n, 2)
    }

    /// The episode so far as JSON: arrived_at, contacts, returns, poses, dps.
    fn episode_json(&self) -> PyResult<String> {
        let env = lock(&self.inner)?;
        let ep = env.episode();
        let pts = |v: &[glam::Vec2]| v.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
        let j = serde_json::json!({
            "tick": ep.tick(),
            "arrived_at": ep.arrived_at(),
            "contacts": ep.contacts(),
            "returns": ep.returns(),
            "poses": pts(ep.poses()),
            "dps": pts(ep.dps()),
        });
        Ok(j.to_string())
    }

    #[getter]
    fn n_agents(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.n_agents())
    }

    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.obs_dim())
    }

    #[getter]
    fn ticks(&self) -> PyResult<u32> {
        Ok(lock(&self.inner)?.ticks())
    }

    #[getter]
    fn pool_size(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.pool_size())
    }
}

/// Many hunts stepped in Rust (`hfc_swarm.VecHunt` wraps it).
#[pyclass(module = "hfc_swarm._core")]
pub struct VecHuntCore {
    inner: Mutex<VecCore>,
}

impl VecHuntCore {
    fn outputs<'py>(py: Python<'py>, v: &VecCore) -> PyResult<VecOut<'py>> {
        let (e, n, d) = (v.n_envs(), v.n_agents(), v.obs_dim());
        Ok((
            PyArray1::from_slice(py, &v.out.obs).reshape([e, n, d])?,
            PyArray1::from_slice(py, &v.out.rewards),
            PyArray1::from_slice(py, &v.out.terminated),
            PyArray1::from_slice(py, &v.out.truncated),
        ))
    }
}

type VecOut<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

#[pymethods]
impl VecHuntCore {
    #[new]
    #[pyo3(signature = (overrides, n_envs, config=None, seed=0, threads=1, reward_progress=1.0, reward_capture=10.0, reward_contact=0.05))]
    #[allow(clippy::too_many_arguments)] // the Python constructor's keyword arguments
    fn new(
        overrides: &str,
        n_envs: usize,
        config: Option<PathBuf>,
        seed: u64,
        threads: usize,
        reward_progress: f32,
        reward_capture: f32,
        reward_contact: f32,
    ) -> PyResult<Self> {
        let cfg = self::config(config, overrides)?;
        let w = weights(reward_progress, reward_capture, reward_contact);
        Ok(Self {
            inner: Mutex::new(VecCore::new(&cfg, w, n_envs, seed, threads)?),
        })
    }

    /// Restart every env (env i from `seed + i`); returns the observations (n_envs, n_agents,
    /// obs_dim).
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let mut v = lock(&self.inner)?;
        v.reset(seed)?;
        Ok(Self::outputs(py, &v)?.0)
    }

    /// Restart env i from `seeds[i]` (a uint64 array of n_envs seeds); the observations.
    fn reset_each<'py>(
        &self,
        py: Python<'py>,
        seeds: numpy::PyReadonlyArray1<'py, u64>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let seeds: Vec<u64> = seeds.as_array().iter().copied().collect();
        let mut v = lock(&self.inner)?;
        v.reset_each(&seeds)?;
        Ok(Self::outputs(py, &v)?.0)
    }

    /// Step every env with `actions` (n_envs, n_agents, 2); returns (obs, team rewards
    /// (n_envs,), terminated (n_envs,), truncated (n_envs,)); finished envs auto-reset.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<VecOut<'py>> {
        let a = values(&actions)?;
        let mut guard = lock(&self.inner)?;
        let v: &mut VecCore = &mut guard;
        py.detach(|| v.step(&a))?;
        Self::outputs(py, v)
    }

    /// What every env's HFC brains command now, (n_envs, n_agents, 2) velocities (advances
    /// the brains by one tick).
    fn hfc_actions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let mut v = lock(&self.inner)?;
        let (e, n) = (v.n_envs(), v.n_agents());
        let mut out = Vec::with_capacity(e * n * 2);
        for env in v.envs_mut() {
            out.extend(
                env.hfc_commands()
                    .iter()
                    .flat_map(|c| c.velocity.to_array()),
            );
        }
        PyArray1::from_vec(py, out).reshape([e, n, 2])
    }

    /// Each env's hunt summary so far, as a JSON list.
    fn summaries_json(&self) -> PyResult<String> {
        let v = lock(&self.inner)?;
        let all: Vec<_> = v.envs().iter().map(HuntEnv::summary).collect();
        serde_json::to_string(&all).map_err(|e| EnvError::Internal(e.to_string()).into())
    }

    #[getter]
    fn n_envs(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.n_envs())
    }

    #[getter]
    fn n_agents(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.n_agents())
    }

    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.obs_dim())
    }
}

/// One whole `swarm sim` hunt (the configured strategy and planner); its summary as JSON.
#[pyfunction]
#[pyo3(signature = (overrides, config=None, seed=0))]
pub fn run_hunt(
    py: Python<'_>,
    overrides: &str,
    config: Option<PathBuf>,
    seed: u64,
) -> PyResult<String> {
    let cfg = settings::build_config(config.as_deref(), overrides)?;
    let s = py
        .detach(|| hfc_core::sim::run_hunt(&cfg, seed))
        .map_err(EnvError::from)?;
    serde_json::to_string(&s).map_err(|e| EnvError::Internal(e.to_string()).into())
}

/// The default configuration as JSON (every key the keyword arguments may name).
#[pyfunction]
pub fn default_config_json() -> PyResult<String> {
    serde_json::to_string(&Config::default()).map_err(|e| EnvError::Internal(e.to_string()).into())
}
