//! `maddpg`: the learned planner — the shipped MADDPG actor μ(o) drives the robot, one
//! batch-1 forward per tick (paper §3.2, decentralized execution).
//!
//! Each tick it builds the planning task's observation (`maddpg::task`: Dp, own velocity, a
//! ring of range readings, the nearest robots with their velocities as observed between the
//! last two ticks) and turns the actor's action into a velocity under the policy's stored
//! action mode (`task::command_velocity`: absolute or residual, bounded, no overshoot, and the
//! same contact-free slide as the baseline planners).
//! Inference is [`crate::maddpg::Actor::act`]: single-threaded, allocation-free, fixed
//! summation order — so `swarm sim` and a robot process compute bit-identical commands from
//! the same ticks.
//!
//! The policy file is `maddpg.policy`; without one it is the shipped policy
//! (`policies/planner-lateral.safetensors` and its sidecar, docs/PLANNER.md "The lateral
//! bound near Dp"), embedded in the executable at build time,
//! so a binary that is installed or copied anywhere still has it. It is loaded once per
//! process and shared
//! ([`shared_policy`]); loading checks the format and observation-layout versions, the
//! checksum, every tensor's shape and the stored observation spec, and every error names the
//! file. `Config::validate` loads it when `planner = "maddpg"`, so a bad file is bad input
//! (exit 2) before any hunt starts.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use glam::Vec2;

use super::{Experience, Planner, PlannerInput};
use crate::config::Config;
use crate::maddpg::exploration::perturb;
use crate::maddpg::task::{
    BodyVelocities, FilterScratch, OBS_LAYOUT_VERSION, ObsScratch, ObsView, ObservationSpec,
    command_velocity_observed, observe_into, observed_velocities,
};
use crate::maddpg::{Actor, MaddpgError, PolicyMeta, load_policy, load_policy_bytes};

/// The shipped policy's weights (produced by `swarm train`, see README), embedded.
pub const SHIPPED_WEIGHTS: &[u8] =
    include_bytes!("../../../../policies/planner-lateral.safetensors");
/// The shipped policy's sidecar (`planner-lateral.json`), embedded.
pub const SHIPPED_SIDECAR: &[u8] = include_bytes!("../../../../policies/planner-lateral.json");
/// The name the shipped policy goes by in messages (it is no file of the running system).
pub const SHIPPED_POLICY_NAME: &str = "(shipped) policies/planner-lateral.safetensors";

/// Why a policy could not be used. The message always names the file.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The file is missing, damaged, of another format or layout version, or has wrong shapes.
    #[error("policy {path}: {source}")]
    Load {
        /// The policy's weights file.
        path: PathBuf,
        /// What the loader found.
        source: MaddpgError,
    },
    /// The file loads but does not fit this build's observation.
    #[error("policy {path}: {reason}")]
    Mismatch {
        /// The policy's weights file.
        path: PathBuf,
        /// What does not fit.
        reason: String,
    },
}

/// A loaded policy: the actor and the observation it was trained on.
#[derive(Debug)]
pub struct Policy {
    /// The actor.
    pub actor: Actor,
    /// The observation spec stored with it.
    pub spec: ObservationSpec,
    /// The sidecar's metadata.
    pub meta: PolicyMeta,
    /// Where it was loaded from.
    pub path: PathBuf,
}

impl Policy {
    /// A policy from an actor in memory (training, tests), checked like a loaded one.
    pub fn from_actor(
        actor: Actor,
        spec: ObservationSpec,
        meta: PolicyMeta,
        path: PathBuf,
    ) -> Result<Self, PolicyError> {
        let mismatch = |reason: String| PolicyError::Mismatch {
            path: path.clone(),
            reason,
        };
        spec.validate()
            .map_err(|e| mismatch(format!("stored observation spec: {e}")))?;
        if actor.obs_dim() != spec.obs_dim() {
            return Err(mismatch(format!(
                "the actor takes {} observation values, its observation spec makes {}",
                actor.obs_dim(),
                spec.obs_dim()
            )));
        }
        Ok(Self {
            actor,
            spec,
            meta,
            path,
        })
    }
}

/// Loads and checks the policy at `path` (no caching).
pub fn load(path: &Path) -> Result<Policy, PolicyError> {
    checked(path, load_policy(path, OBS_LAYOUT_VERSION))
}

/// The shipped policy, checked like a file (no caching).
pub fn load_shipped() -> Result<Policy, PolicyError> {
    let path = Path::new(SHIPPED_POLICY_NAME);
    checked(
        path,
        load_policy_bytes(SHIPPED_WEIGHTS, path, SHIPPED_SIDECAR, OBS_LAYOUT_VERSION),
    )
}

fn checked(
    path: &Path,
    loaded: Result<(Actor, PolicyMeta), MaddpgError>,
) -> Result<Policy, PolicyError> {
    let (actor, meta) = loaded.map_err(|source| PolicyError::Load {
        path: path.to_path_buf(),
        source,
    })?;
    let spec = meta
        .observation
        .clone()
        .ok_or_else(|| PolicyError::Mismatch {
            path: path.to_path_buf(),
            reason: "the sidecar stores no observation spec".into(),
        })?;
    Policy::from_actor(actor, spec, meta, path.to_path_buf())
}

/// The policy file `cfg` asks for, or [`SHIPPED_POLICY_NAME`] for the shipped one (for
/// messages).
pub fn policy_path(cfg: &Config) -> PathBuf {
    cfg.maddpg
        .policy
        .clone()
        .unwrap_or_else(|| PathBuf::from(SHIPPED_POLICY_NAME))
}

/// Policies this process has loaded, by file (`None`: the shipped one); only successful
/// loads are kept.
type LoadedPolicies = Vec<(Option<PathBuf>, Arc<Policy>)>;
static LOADED: Mutex<LoadedPolicies> = Mutex::new(Vec::new());

/// The policy of `cfg`, loaded once per process and shared by every robot.
pub fn shared_policy(cfg: &Config) -> Result<Arc<Policy>, PolicyError> {
    let key = cfg.maddpg.policy.clone();
    if let Ok(cache) = LOADED.lock()
        && let Some((_, p)) = cache.iter().find(|(k, _)| *k == key)
    {
        return Ok(p.clone());
    }
    let policy = Arc::new(match &key {
        Some(path) => load(path)?,
        None => load_shipped()?,
    });
    if let Ok(mut cache) = LOADED.lock() {
        cache.push((key, policy.clone()));
    }
    Ok(policy)
}

/// The learned planner of one robot.
#[derive(Debug)]
pub struct MaddpgPlanner {
    policy: Option<Arc<Policy>>,
    prev_bodies: Vec<Vec2>,
    body_vel: Vec<Vec2>,
    obs: Vec<f32>,
    scratch: ObsScratch,
    filter: FilterScratch,
    /// The action of the last tick, `None` before the first or when the actor failed.
    last_action: Option<[f32; 2]>,
    /// Exploration noise added to the actor's action (online training only).
    explore: Option<[f32; 2]>,
}

impl MaddpgPlanner {
    /// A planner driven by `policy`.
    pub fn new(policy: Arc<Policy>) -> Self {
        Self {
            obs: Vec::with_capacity(policy.spec.obs_dim()),
            policy: Some(policy),
            prev_bodies: Vec::new(),
            body_vel: Vec::new(),
            scratch: ObsScratch::default(),
            filter: FilterScratch::default(),
            last_action: None,
            explore: None,
        }
    }

    /// The planner of `cfg`'s policy. If the policy does not load — which `Config::validate`
    /// rules out for every config the binaries run — the robot holds still rather than panic,
    /// and the error is printed once.
    pub fn from_config(cfg: &Config) -> Self {
        match shared_policy(cfg) {
            Ok(p) => Self::new(p),
            Err(e) => {
                eprintln!("maddpg planner: {e}; this robot holds still");
                Self {
                    policy: None,
                    prev_bodies: Vec::new(),
                    body_vel: Vec::new(),
                    obs: Vec::new(),
                    scratch: ObsScratch::default(),
                    filter: FilterScratch::default(),
                    last_action: None,
                    explore: None,
                }
            }
        }
    }
}

impl Planner for MaddpgPlanner {
    fn velocity(&mut self, input: &PlannerInput<'_>) -> Vec2 {
        let Some(policy) = &self.policy else {
            return Vec2::ZERO;
        };
        // Every body's velocity only for the safety filter, which extrapolates them all; the
        // observation reads those of its few neighbours, each computed where it is read.
        let filtered = policy.spec.safety_filter;
        self.body_vel.clear();
        if filtered {
            observed_velocities(
                &self.prev_bodies,
                input.bodies,
                input.dt,
                &mut self.body_vel,
            );
        }
        let view = ObsView {
            pose: input.pose,
            velocity: input.velocity,
            dp: input.dp,
            bodies: input.bodies,
            body_velocities: if filtered {
                BodyVelocities::Given(&self.body_vel)
            } else {
                BodyVelocities::Between {
                    prev: &self.prev_bodies,
                    dt: input.dt,
                }
            },
            map: input.map,
            radius: input.radius,
            max_speed: input.max_speed,
        };
        observe_into(&policy.spec, &view, &mut self.scratch, &mut self.obs);
        self.prev_bodies.clear();
        self.prev_bodies.extend_from_slice(input.bodies);
        match policy.actor.act(&self.obs) {
            Ok(a) => {
                let a = match self.explore {
                    Some(noise) => perturb(a, noise),
                    None => a,
                };
                self.last_action = Some(a);
                command_velocity_observed(
                    a,
                    input,
                    &policy.spec,
                    &self.body_vel,
                    &mut self.filter,
                    &self.scratch,
                )
            }
            Err(_) => {
                self.last_action = None;
                Vec2::ZERO
            }
        }
    }

    fn experience(&self) -> Option<Experience<'_>> {
        self.last_action.map(|action| Experience {
            obs: &self.obs,
            action,
        })
    }

    fn actor_sizes(&self) -> Option<Vec<usize>> {
        self.policy.as_ref().map(|p| p.actor.layer_sizes())
    }

    fn set_exploration(&mut self, noise: Option<[f32; 2]>) {
        self.explore = noise;
    }

    fn swap_actor(&mut self, actor: Actor) -> bool {
        let Some(old) = &self.policy else {
            return false;
        };
        match Policy::from_actor(actor, old.spec.clone(), old.meta.clone(), old.path.clone()) {
            Ok(p) => {
                self.policy = Some(Arc::new(p));
                true
            }
            Err(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maddpg::save_policy;
    use crate::world::map::Map;

    fn policy_in(dir: &Path) -> PathBuf {
        policy_with(dir, ObservationSpec::default())
    }

    fn policy_with(dir: &Path, spec: ObservationSpec) -> PathBuf {
        let actor = Actor::random(&[spec.obs_dim(), 16, 2], 1).unwrap();
        let path = dir.join("p.safetensors");
        let meta = PolicyMeta {
            agent: 0,
            step: 1,
            layout_version: OBS_LAYOUT_VERSION,
            observation: Some(spec),
            source: None,
        };
        save_policy(&path, &actor, &meta).unwrap();
        path
    }

    #[test]
    fn same_ticks_give_bit_identical_commands() {
        let dir = tempfile::tempdir().unwrap();
        let policy = Arc::new(load(&policy_in(dir.path())).unwrap());
        let map = Map::new(20.0, 20.0, vec![]);
        let run = || {
            let mut p = MaddpgPlanner::new(policy.clone());
            let mut bodies = vec![Vec2::new(3.0, 3.0), Vec2::new(4.0, 3.5)];
            let mut out = Vec::new();
            for t in 0..5 {
                let input = PlannerInput {
                    pose: bodies[0],
                    velocity: Vec2::ZERO,
                    dp: Vec2::new(8.0, 6.0),
                    bodies: &bodies,
                    map: &map,
                    radius: 0.25,
                    max_speed: 4.0,
                    dt: 0.1,
                    new_goal: t == 0,
                };
                let v = p.velocity(&input);
                assert!(v.length() <= 4.0 + 1e-5);
                out.push(v.to_array().map(f32::to_bits));
                bodies[0] += v * 0.1;
                bodies[1] += Vec2::new(0.1, 0.0);
            }
            out
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn a_residual_policy_drives_its_action_as_a_deviation_from_straight() {
        use crate::maddpg::ActionMode;
        use crate::maddpg::task::{action_velocity, command_velocity_filtered};
        let dir = tempfile::tempdir().unwrap();
        let spec = ObservationSpec {
            action: ActionMode::Residual,
            safety_filter: true,
            ..Default::default()
        };
        let policy = Arc::new(load(&policy_with(dir.path(), spec.clone())).unwrap());
        assert_eq!(
            policy.spec, spec,
            "the mode is stored in the file and read back"
        );
        let map = Map::new(20.0, 20.0, vec![]);
        let bodies = vec![Vec2::new(3.0, 3.0), Vec2::new(9.0, 9.5)];
        let input = PlannerInput {
            pose: bodies[0],
            velocity: Vec2::ZERO,
            dp: Vec2::new(3.2, 3.1),
            bodies: &bodies,
            map: &map,
            radius: 0.25,
            max_speed: 4.0,
            dt: 0.1,
            new_goal: true,
        };
        let mut p = MaddpgPlanner::new(policy.clone());
        let v = p.velocity(&input);
        let a = p.experience().unwrap().action;
        let want = command_velocity_filtered(a, &input, &spec, &[], &mut FilterScratch::default());
        assert_eq!(
            v.to_array().map(f32::to_bits),
            want.to_array().map(f32::to_bits)
        );
        let (pose, dp) = (input.pose, input.dp);
        let r = action_velocity(&spec, a, pose, dp, 4.0, 0.1);
        let abs = action_velocity(&ObservationSpec::default(), a, pose, dp, 4.0, 0.1);
        assert!(
            (v - r).length() < 1e-5,
            "free space: no slide ({v} against {r})"
        );
        assert!((r - abs).length() > 1e-3, "the modes differ: {r} {abs}");
    }

    #[test]
    fn the_lateral_policy_is_planner_path_with_the_bound_near_dp() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../policies");
        let path = load(&root.join("planner-path.safetensors")).unwrap();
        let lateral = load(&root.join("planner-lateral.safetensors")).unwrap();
        assert_eq!(lateral.actor, path.actor, "the same weights");
        let want = ObservationSpec {
            lateral_radius: 1.0,
            ..path.spec.clone()
        };
        assert_eq!(lateral.spec, want, "planner-path's spec plus the bound");
        // Near Dp the two files drive differently (the bound), far from it alike.
        let map = Map::new(20.0, 20.0, vec![]);
        let bodies = vec![Vec2::new(3.0, 3.0), Vec2::new(3.0, 3.6)];
        let drive = |policy: &Arc<Policy>, dp: Vec2| {
            let input = PlannerInput {
                pose: bodies[0],
                velocity: Vec2::ZERO,
                dp,
                bodies: &bodies,
                map: &map,
                radius: 0.25,
                max_speed: 4.0,
                dt: 0.1,
                new_goal: true,
            };
            MaddpgPlanner::new(policy.clone()).velocity(&input)
        };
        let (path, lateral) = (Arc::new(path), Arc::new(lateral));
        let far = Vec2::new(9.0, 7.0);
        assert_eq!(drive(&path, far), drive(&lateral, far));
        let near = Vec2::new(3.3, 3.1);
        let (a, b) = (drive(&path, near), drive(&lateral, near));
        let u = (near - bodies[0]).normalize();
        let side = |v: Vec2| (v - u * v.dot(u)).length();
        assert!(side(b) < side(a), "{a} {b}");
    }

    #[test]
    fn exploration_noise_moves_the_action_it_reports() {
        let dir = tempfile::tempdir().unwrap();
        let policy = Arc::new(load(&policy_in(dir.path())).unwrap());
        let map = Map::new(20.0, 20.0, vec![]);
        let bodies = vec![Vec2::new(3.0, 3.0), Vec2::new(4.0, 3.5)];
        let input = PlannerInput {
            pose: bodies[0],
            velocity: Vec2::ZERO,
            dp: Vec2::new(8.0, 6.0),
            bodies: &bodies,
            map: &map,
            radius: 0.25,
            max_speed: 4.0,
            dt: 0.1,
            new_goal: true,
        };
        let step = |noise| {
            let mut p = MaddpgPlanner::new(policy.clone());
            p.set_exploration(noise);
            let v = p.velocity(&input);
            (v, p.experience().unwrap().action, p.obs.clone())
        };
        let (v0, a0, o0) = step(None);
        assert_eq!(
            a0,
            policy.actor.act(&o0).unwrap(),
            "no noise: the actor's action"
        );
        let noise = [0.25, -0.5];
        let (v1, a1, o1) = step(Some(noise));
        assert_eq!(o1, o0);
        assert_eq!(
            a1,
            perturb(a0, noise),
            "the noisy action is the one reported"
        );
        assert_ne!(v1, v0, "and the one driven");
    }

    #[test]
    fn bad_files_are_refused_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nothing.safetensors");
        let e = load(&missing).unwrap_err().to_string();
        assert!(e.contains("nothing.safetensors"), "{e}");
        let path = policy_in(dir.path());
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let e = load(&path).unwrap_err().to_string();
        assert!(
            e.contains("p.safetensors") && e.contains("truncated"),
            "{e}"
        );
    }
}
