//! A swarm's namespace in iceoryx2: its config, its nodes, its services.
//!
//! Every swarm uses iceoryx2's default configuration (resource prefix `iox2_`, root
//! `/tmp/iceoryx2/`), the one every iceoryx2 tool and binding starts with, so `iox2 service
//! list` and `iox2 node list` show a running swarm without a config file. Swarms stay apart
//! by name: every service is `hfc/<swarm-id>/v<layout>/…` and every node `hfc/<swarm-id>/<role>`
//! (e.g. `hfc/s1/robot-3`). Because a swarm id never contains `/`, the name prefix
//! `hfc/<swarm-id>/` of one swarm is never a prefix of another's.
//!
//! Invariants: listing and cleanup only ever see this swarm's nodes (by name) — a dead node
//! of another swarm or of a foreign iceoryx2 application is never touched, which is why
//! iceoryx2's own "clean every dead node on node creation" is switched off in the config and
//! replaced by [`SwarmScope::remove_dead_nodes`]. Nothing here deletes files by hand: stale
//! resources are removed only through iceoryx2's dead-node cleanup. The one file iceoryx2
//! keeps per prefix after its nodes are gone (the node-id counter) is shared by every
//! iceoryx2 application on the machine and is left alone.

use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::{NodeCleanupFailure, NodeState, NodeView};
use iceoryx2::prelude::{CallbackProgression, Node, ServiceName, ipc, set_log_level_from_env_or};
use iceoryx2::service::Service as _;
use iceoryx2_path::to_iceoryx_path;
use shm_layout::{Service, service_name, validate_swarm_id};

use super::IpcError;

/// Prefix of the iceoryx2 node names of swarm `swarm_id`: `hfc/<swarm-id>/`.
pub fn node_name_prefix(swarm_id: &str) -> Result<String, IpcError> {
    validate_swarm_id(swarm_id)?;
    Ok(format!("hfc/{swarm_id}/"))
}

/// Raises iceoryx2's log level to `Error` (unless `IOX2_LOG_LEVEL` says otherwise, or
/// `RUST_LOG` asks for more: [`crate::logging::iceoryx2_level`]), so that a process does not
/// print iceoryx2's "No config file was loaded" warning or the debug trail of every handled
/// failure. Called once by [`SwarmScope::new`]; calling it again is harmless.
pub fn quiet_iceoryx2_logs() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(crate::logging::iceoryx2_level()));
}

/// The namespace of one swarm: its id, the iceoryx2 config every process of the swarm uses
/// (iceoryx2's default, with cleanup of foreign dead nodes switched off), and the queries over
/// what exists in it.
#[derive(Debug, Clone)]
pub struct SwarmScope {
    swarm_id: String,
    node_prefix: String,
    config: Config,
}

impl SwarmScope {
    /// The scope of `swarm_id` in iceoryx2's default configuration (root `/tmp/iceoryx2/`).
    pub fn new(swarm_id: &str) -> Result<Self, IpcError> {
        quiet_iceoryx2_logs();
        let node_prefix = node_name_prefix(swarm_id)?;
        let mut config = Config::default();
        // iceoryx2 would clean every dead node on the machine on node creation and
        // destruction; a swarm cleans only its own (`remove_dead_nodes`).
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        Ok(Self {
            swarm_id: swarm_id.to_string(),
            node_prefix,
            config,
        })
    }

    /// The scope of `swarm_id` with iceoryx2's node and service files under `root` (an
    /// absolute directory; created on first use) instead of the default root. Shared memory
    /// still lives in `/dev/shm`, named by iceoryx2 after port ids. Tests and benchmarks use a
    /// temporary directory here; iceoryx2's tools see such a swarm only with that root.
    pub fn with_root(swarm_id: &str, root: &Path) -> Result<Self, IpcError> {
        let mut scope = Self::new(swarm_id)?;
        let path = to_iceoryx_path(root)?;
        scope.config.global.set_root_path(&path);
        Ok(scope)
    }

    /// The swarm id.
    pub fn swarm_id(&self) -> &str {
        &self.swarm_id
    }

    /// The iceoryx2 config of the swarm.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The iceoryx2 node name of this swarm's process `role` (`world`, `robot-3`, …):
    /// `hfc/<swarm-id>/<role>`.
    pub fn node_name(&self, role: &str) -> String {
        format!("{}{role}", self.node_prefix)
    }

    /// The role of an iceoryx2 node name of this swarm (`hfc/<id>/robot-3` → `robot-3`),
    /// `None` for a node of another swarm or application.
    pub fn role_of<'a>(&self, node_name: &'a str) -> Option<&'a str> {
        node_name.strip_prefix(self.node_prefix.as_str())
    }

    /// The directory under which iceoryx2 keeps the swarm's node and service files.
    pub fn root_path(&self) -> PathBuf {
        PathBuf::from(self.config.global.root_path().to_string())
    }

    /// The service name of `service` in this swarm (see [`shm_layout::service_name`]).
    pub fn service_name(&self, service: Service) -> Result<String, IpcError> {
        Ok(service_name(&self.swarm_id, service)?)
    }

    pub(crate) fn iceoryx_service_name(&self, service: Service) -> Result<ServiceName, IpcError> {
        let name = self.service_name(service)?;
        ServiceName::new(&name).map_err(|e| IpcError::Iceoryx2Name {
            what: "service name",
            value: name.clone(),
            reason: format!("{e:?}"),
        })
    }

    /// The name prefix every service of this swarm has: `hfc/<swarm-id>/`.
    fn service_prefix(&self) -> String {
        format!("hfc/{}/", self.swarm_id)
    }

    /// Every iceoryx2 node of this swarm on this machine, alive or dead (a node whose name
    /// cannot be read — being created, removed, or another user's — is not listed: it cannot
    /// be told apart from a foreign one).
    pub fn list_nodes(&self) -> Result<Vec<NodeInfo>, IpcError> {
        let mut nodes = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            let info = NodeInfo::from_state(&state);
            if let Some(role) = self.role_of(&info.full_name) {
                nodes.push(NodeInfo {
                    name: role.to_string(),
                    ..info
                });
            }
            CallbackProgression::Continue
        })
        .map_err(|source| IpcError::ListNodes {
            swarm_id: self.swarm_id.clone(),
            source,
        })?;
        nodes.sort_by(|a, b| a.id.cmp(&b.id));
        Ok(nodes)
    }

    /// Every iceoryx2 service of this swarm on this machine (each topic appears twice: once
    /// as publish-subscribe, once as its paired event service).
    pub fn list_services(&self) -> Result<Vec<ServiceInfo>, IpcError> {
        let prefix = self.service_prefix();
        let mut services = Vec::new();
        ipc::Service::list(&self.config, |details| {
            let name = details.static_details.name().as_str();
            if !name.starts_with(&prefix) {
                return CallbackProgression::Continue;
            }
            let types = match details.static_details.messaging_pattern() {
                iceoryx2::service::static_config::messaging_pattern::MessagingPattern::PublishSubscribe(c) => {
                    let t = c.message_type_details();
                    Some((
                        t.payload.type_name().to_string(),
                        t.user_header.type_name().to_string(),
                    ))
                }
                _ => None,
            };
            services.push(ServiceInfo {
                name: name.to_string(),
                pattern: details.static_details.messaging_pattern().to_string(),
                nodes: details.dynamic_details.as_ref().map(|d| d.nodes.len()),
                payload_type: types.as_ref().map(|t| t.0.clone()),
                user_header_type: types.map(|t| t.1),
            });
            CallbackProgression::Continue
        })
        .map_err(|source| IpcError::ListServices {
            swarm_id: self.swarm_id.clone(),
            source,
        })?;
        services.sort_by(|a, b| (&a.name, &a.pattern).cmp(&(&b.name, &b.pattern)));
        Ok(services)
    }

    /// What of the swarm exists right now, one line per node (alive or dead) and service, as
    /// iceoryx2 lists them: empty once every process of the swarm is gone and cleaned up.
    /// Tests check it after a hunt; with iceoryx2 naming its shared memory after port ids,
    /// this listing (not a file name pattern) is what attributes resources to a swarm.
    pub fn residue(&self) -> Result<Vec<String>, IpcError> {
        let mut out: Vec<String> = self
            .list_nodes()?
            .into_iter()
            .map(|n| {
                format!(
                    "node {} ({:?}, pid {})",
                    n.full_name,
                    n.liveness,
                    n.pid.map_or("?".into(), |p| p.to_string())
                )
            })
            .collect();
        out.extend(
            self.list_services()?
                .into_iter()
                .map(|s| format!("service {} ({})", s.name, s.pattern)),
        );
        Ok(out)
    }

    /// Removes the stale resources of every dead node of the swarm (a process that died
    /// without dropping its node), and of no other node. Needs no node of its own, so
    /// `swarm-ctl` can call it. A node another process is already cleaning counts as skipped,
    /// not as an error. A crashed child that its parent has not reaped still counts as alive.
    pub fn remove_dead_nodes(&self) -> Result<CleanupReport, IpcError> {
        Ok(self.survey()?.cleanup)
    }

    /// One pass over the machine's nodes that both lists the swarm's nodes (as
    /// [`SwarmScope::list_nodes`], as they were before the cleanup) and removes its dead ones
    /// (as [`SwarmScope::remove_dead_nodes`]). A starting robot needs both; each pass parses
    /// every node's details file, which at hundreds of robots costs more than the rest of
    /// its start (`swarm bench swarm --hunters 1024`, BENCHMARKS.md).
    pub fn survey(&self) -> Result<Survey, IpcError> {
        let mut dead = Vec::new();
        let mut nodes = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            let info = NodeInfo::from_state(&state);
            if let Some(role) = self.role_of(&info.full_name) {
                nodes.push(NodeInfo {
                    name: role.to_string(),
                    ..info
                });
                if let NodeState::Dead(view) = state {
                    dead.push(view);
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|source| IpcError::ListNodes {
            swarm_id: self.swarm_id.clone(),
            source,
        })?;
        nodes.sort_by(|a, b| a.id.cmp(&b.id));
        let mut cleanup = CleanupReport::default();
        for view in dead {
            match view.blocking_remove_stale_resources(CLEANUP_WAIT) {
                Ok(()) => cleanup.cleaned += 1,
                Err(
                    NodeCleanupFailure::ResourcesAlreadyCleanedUp
                    | NodeCleanupFailure::AnotherInstanceIsCleaningUpTheNode
                    | NodeCleanupFailure::Interrupt,
                ) => cleanup.skipped += 1,
                Err(_) => cleanup.failed += 1,
            }
        }
        Ok(Survey { nodes, cleanup })
    }
}

/// How long a cleanup waits for another thread or process that is cleaning the same dead
/// node (iceoryx2 lets only one thread per process clean at a time).
pub(crate) const CLEANUP_WAIT: Duration = Duration::from_millis(100);

/// What [`SwarmScope::survey`] found: the swarm's nodes, and what cleaning its dead ones did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Survey {
    /// The swarm's nodes as listed before the cleanup, sorted by id.
    pub nodes: Vec<NodeInfo>,
    /// The cleanup of the dead ones among them.
    pub cleanup: CleanupReport,
}

/// Liveness of a node as iceoryx2 sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeLiveness {
    /// Its process holds the node's monitor lock.
    Alive,
    /// Its process is gone without cleaning up; [`SwarmScope::remove_dead_nodes`] removes it.
    Dead,
    /// This process may not inspect it (another user).
    Inaccessible,
    /// Its files are incomplete or inconsistent (being created or removed right now).
    Undefined,
}

/// One node of a swarm, as listed by [`SwarmScope::list_nodes`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// iceoryx2's unique node id.
    pub id: String,
    /// The node's role in the swarm, as given at creation (`world`, `robot-3`, `ctl-PID`).
    pub name: String,
    /// The full iceoryx2 node name, `hfc/<swarm-id>/<role>`.
    pub full_name: String,
    /// Process id of the owner, if readable.
    pub pid: Option<i32>,
    /// Executable file name of the owner, if readable.
    pub executable: Option<String>,
    /// Alive, dead, or not inspectable.
    pub liveness: NodeLiveness,
}

impl NodeInfo {
    fn from_state(state: &NodeState<ipc::Service>) -> Self {
        let (liveness, details) = match state {
            NodeState::Alive(view) => (NodeLiveness::Alive, view.details().clone()),
            NodeState::Dead(view) => (NodeLiveness::Dead, view.details().clone()),
            NodeState::Inaccessible(_) => (NodeLiveness::Inaccessible, None),
            NodeState::Undefined(_) => (NodeLiveness::Undefined, None),
        };
        let full_name = details
            .as_ref()
            .map(|d| d.name().as_str().to_string())
            .unwrap_or_default();
        Self {
            id: state.node_id().to_string(),
            name: full_name.clone(),
            full_name,
            pid: details.as_ref().map(|d| d.process_id().value()),
            executable: details
                .as_ref()
                .map(|d| d.executable().as_str().to_string()),
            liveness,
        }
    }
}

/// One service of a swarm, as listed by [`SwarmScope::list_services`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceInfo {
    /// Service name (`hfc/<swarm-id>/v<N>/...`).
    pub name: String,
    /// Messaging pattern: `PublishSubscribe`, `Event`, ...
    pub pattern: String,
    /// Number of nodes attached, if the service's dynamic state was readable.
    pub nodes: Option<usize>,
    /// Publish-subscribe: the payload's type name (`hfc.WorldTick.v3`, or the element type of
    /// a slice).
    pub payload_type: Option<String>,
    /// Publish-subscribe: the user header's type name (`()` when there is none).
    pub user_header_type: Option<String>,
}

/// Outcome of a dead-node cleanup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CleanupReport {
    /// Dead nodes whose resources were removed.
    pub cleaned: u64,
    /// Dead nodes left for now: another thread or process is cleaning them, or a signal
    /// interrupted the cleanup.
    pub skipped: u64,
    /// Dead nodes whose cleanup failed (no permission, another iceoryx2 version, or
    /// resources iceoryx2 could not interpret); they stay listed as dead.
    pub failed: u64,
}

mod iceoryx2_path {
    use std::path::Path;

    use iceoryx2::prelude::{Path as IoxPath, SemanticString};

    use crate::ipc::IpcError;

    /// Converts an absolute directory into iceoryx2's path type (with a trailing separator, as
    /// iceoryx2's own default root has).
    pub(super) fn to_iceoryx_path(root: &Path) -> Result<IoxPath, IpcError> {
        let refuse = |reason: &str| IpcError::InvalidRoot {
            path: root.to_path_buf(),
            reason: reason.to_string(),
        };
        if !root.is_absolute() {
            return Err(refuse("it is not an absolute path"));
        }
        let text = root
            .to_str()
            .ok_or_else(|| refuse("it is not valid UTF-8"))?;
        let text = if text.ends_with('/') {
            text.to_string()
        } else {
            format!("{text}/")
        };
        IoxPath::new(text.as_bytes()).map_err(|e| refuse(&format!("iceoryx2 refused it: {e:?}")))
    }
}
