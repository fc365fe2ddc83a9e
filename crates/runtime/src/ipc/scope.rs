//! A swarm's namespace in iceoryx2: its config, its nodes, its services.
//!
//! Every iceoryx2 resource of a swarm carries the prefix `hfc.<swarm-id>.` (shared memory in
//! `/dev/shm`, node and service files under the root directory). Because a swarm id never
//! contains `.`, no swarm's prefix is a prefix of another's, so listing the nodes or services
//! of one swarm never shows another's. Nothing here deletes files by hand: stale resources are
//! removed only through iceoryx2's dead-node cleanup.

use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::{NodeCleanupFailure, NodeState, NodeView};
use iceoryx2::prelude::{
    CallbackProgression, FileName, LogLevel, Node, SemanticString, ServiceName, ipc,
    set_log_level_from_env_or,
};
use iceoryx2::service::Service as _;
use iceoryx2_path::to_iceoryx_path;
use shm_layout::{Service, service_name, validate_swarm_id};

use super::IpcError;

/// Prefix of every iceoryx2 resource of swarm `swarm_id`: `hfc.<swarm-id>.`.
pub fn swarm_prefix(swarm_id: &str) -> Result<String, IpcError> {
    validate_swarm_id(swarm_id)?;
    Ok(format!("hfc.{swarm_id}."))
}

/// Raises iceoryx2's log level to `Error` (unless `IOX2_LOG_LEVEL` says otherwise), so that a
/// process does not print iceoryx2's "No config file was loaded" warning or the debug trail of
/// every handled failure. Called once by [`SwarmScope::new`]; calling it again is harmless.
pub fn quiet_iceoryx2_logs() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

/// The namespace of one swarm: its id, the iceoryx2 config (prefix, root directory) every
/// process of the swarm must use, and the queries over what exists in it.
#[derive(Debug, Clone)]
pub struct SwarmScope {
    swarm_id: String,
    config: Config,
}

impl SwarmScope {
    /// The scope of `swarm_id` under iceoryx2's default root directory (`/tmp/iceoryx2/`).
    pub fn new(swarm_id: &str) -> Result<Self, IpcError> {
        quiet_iceoryx2_logs();
        let prefix = swarm_prefix(swarm_id)?;
        let mut config = Config::default();
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|e| IpcError::Iceoryx2Name {
                what: "prefix",
                value: prefix.clone(),
                reason: format!("{e:?}"),
            })?;
        Ok(Self {
            swarm_id: swarm_id.to_string(),
            config,
        })
    }

    /// The scope of `swarm_id` with iceoryx2's node and service files under `root` (an
    /// absolute directory; created on first use). Shared memory still lives in `/dev/shm`,
    /// separated by the swarm's prefix. Tests use a temporary directory here.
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

    /// The iceoryx2 config of the swarm (prefix and root set, defaults otherwise).
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The resource prefix `hfc.<swarm-id>.`.
    pub fn prefix(&self) -> &str {
        self.config.global.prefix.as_str()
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

    /// Every iceoryx2 node of this swarm on this machine, alive or dead.
    pub fn list_nodes(&self) -> Result<Vec<NodeInfo>, IpcError> {
        let mut nodes = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            nodes.push(NodeInfo::from_state(&state));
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
        let mut services = Vec::new();
        ipc::Service::list(&self.config, |details| {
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
                name: details.static_details.name().as_str().to_string(),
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

    /// Removes the stale resources of every dead node of the swarm (a process that died
    /// without dropping its node). Needs no node of its own, so `swarm-ctl` can call it. A node
    /// another process is already cleaning counts as skipped, not as an error. A crashed child
    /// that its parent has not reaped still counts as alive.
    pub fn remove_dead_nodes(&self) -> Result<CleanupReport, IpcError> {
        let mut dead = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Dead(view) = state {
                dead.push(view);
            }
            CallbackProgression::Continue
        })
        .map_err(|source| IpcError::ListNodes {
            swarm_id: self.swarm_id.clone(),
            source,
        })?;
        let mut report = CleanupReport::default();
        for view in dead {
            match view.blocking_remove_stale_resources(CLEANUP_WAIT) {
                Ok(()) => report.cleaned += 1,
                Err(
                    NodeCleanupFailure::ResourcesAlreadyCleanedUp
                    | NodeCleanupFailure::AnotherInstanceIsCleaningUpTheNode
                    | NodeCleanupFailure::Interrupt,
                ) => report.skipped += 1,
                Err(_) => report.failed += 1,
            }
        }
        Ok(report)
    }
}

/// How long a cleanup waits for another thread or process that is cleaning the same dead
/// node (iceoryx2 lets only one thread per process clean at a time).
pub(crate) const CLEANUP_WAIT: Duration = Duration::from_millis(100);

impl SwarmScope {
    /// Removes the one resource iceoryx2 keeps for a prefix after all its nodes are gone: the
    /// 4-byte node-id counter segment (`/dev/shm/<prefix>…_node.<version>.global_mgmt`),
    /// which iceoryx2 creates without owner and never removes by itself. Call it when a swarm
    /// is over (the launcher at the end of a run, a test at its end); afterwards nothing of the
    /// swarm is left in shared memory. Refuses with [`IpcError::SwarmInUse`] while any node of
    /// the swarm, alive or dead, is listed. Returns whether the segment existed.
    ///
    /// Uses iceoryx2's own removal routine (from its `testing` module, whose precondition —
    /// no process of this prefix running — is what the node check establishes); a process that
    /// starts concurrently gets a fresh counter, and node ids stay unique because they also
    /// contain the pid and the creation time.
    pub fn release_namespace(&self) -> Result<bool, IpcError> {
        let nodes = self.list_nodes()?;
        if !nodes.is_empty() {
            return Err(IpcError::SwarmInUse {
                swarm_id: self.swarm_id.clone(),
                nodes: nodes.len(),
            });
        }
        // SAFETY: no node of this prefix exists (checked just above), which is the documented
        // precondition of removing the global management segment.
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&self.config) }
            .map_err(|e| IpcError::ReleaseNamespace {
                swarm_id: self.swarm_id.clone(),
                reason: format!("{e:?}"),
            })
    }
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
    /// The node name given at creation (empty if unknown).
    pub name: String,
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
        Self {
            id: state.node_id().to_string(),
            name: details
                .as_ref()
                .map(|d| d.name().as_str().to_string())
                .unwrap_or_default(),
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
    /// Publish-subscribe: the payload's type name (`hfc.WorldTick.v2`, or the element type of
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
