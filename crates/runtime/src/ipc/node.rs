//! The one iceoryx2 node of a process, and the ports it hands out.

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::{NodeBuilder, NodeName, SignalHandlingMode, ipc};
use shm_layout::Service;

use super::IpcError;
use super::scope::{CleanupReport, SwarmScope};
use super::topic::TopicQos;

/// A process's node in a swarm. Every port of the process is created through it; dropping
/// the node and all its ports removes everything the process created in shared memory.
///
/// The ports it hands out are not `Send` (iceoryx2's `ipc::Service` ports are
/// single-threaded): a process with several threads talking over iceoryx2 uses one node per
/// thread.
#[derive(Debug)]
pub struct SwarmNode {
    scope: SwarmScope,
    node: iceoryx2::node::Node<ipc::Service>,
    startup_cleanup: CleanupReport,
    /// The swarm's robots, when this process knows them: the services it creates are sized
    /// for them ([`TopicQos::for_swarm`]), else for any swarm ([`TopicQos::for_service`]).
    hunters: Option<usize>,
}

impl SwarmNode {
    /// Creates the node of role `name` (e.g. `world`, `robot-3`) in `scope`; iceoryx2 lists
    /// it as `hfc/<swarm-id>/<name>`. The stale resources of the swarm's dead nodes (and of no
    /// other node) are removed right after; the count is in [`SwarmNode::startup_cleanup`]. SIGINT/SIGTERM are caught by iceoryx2 and reported by
    /// [`SwarmNode::termination_requested`] and as [`IpcError::Interrupted`] from a blocking
    /// wait, so that the process can drop its ports and leave nothing behind.
    pub fn create(scope: &SwarmScope, name: &str) -> Result<Self, IpcError> {
        Self::create_with_signal_handling(
            scope,
            name,
            SignalHandlingMode::HandleTerminationRequests,
        )
    }

    /// As [`SwarmNode::create`], choosing whether iceoryx2 installs SIGINT/SIGTERM handlers
    /// (`Disabled` when the binary installs its own, e.g. with `ctrlc`).
    pub fn create_with_signal_handling(
        scope: &SwarmScope,
        name: &str,
        signals: SignalHandlingMode,
    ) -> Result<Self, IpcError> {
        let node = Self::create_bare(scope, name, signals)?;
        let startup_cleanup = scope.remove_dead_nodes()?;
        Ok(Self {
            startup_cleanup,
            ..node
        })
    }

    /// As [`SwarmNode::create_with_signal_handling`] for a process that has just run
    /// [`SwarmScope::survey`] (which cleaned the dead nodes): no second pass over the nodes.
    /// `survey`'s cleanup is reported as this node's [`SwarmNode::startup_cleanup`].
    pub fn create_after_survey(
        scope: &SwarmScope,
        name: &str,
        signals: SignalHandlingMode,
        survey: &super::Survey,
    ) -> Result<Self, IpcError> {
        Ok(Self {
            startup_cleanup: survey.cleanup,
            ..Self::create_bare(scope, name, signals)?
        })
    }

    fn create_bare(
        scope: &SwarmScope,
        name: &str,
        signals: SignalHandlingMode,
    ) -> Result<Self, IpcError> {
        let full_name = scope.node_name(name);
        let node_name = NodeName::new(&full_name).map_err(|e| IpcError::Iceoryx2Name {
            what: "node name",
            value: full_name.clone(),
            reason: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(scope.config())
            .signal_handling_mode(signals)
            .create::<ipc::Service>()
            .map_err(|source: NodeCreationFailure| IpcError::NodeCreate {
                swarm_id: scope.swarm_id().to_string(),
                node: name.to_string(),
                source,
            })?;
        Ok(Self {
            scope: scope.clone(),
            node,
            startup_cleanup: CleanupReport::default(),
            hunters: None,
        })
    }

    /// This node in a swarm of `hunters` robots: the services it creates from now on are
    /// sized for them (the world, its robots, the launcher and the trainer know the size;
    /// observers do not, and create services for any size).
    pub fn sized_for(self, hunters: usize) -> Self {
        Self {
            hunters: Some(hunters),
            ..self
        }
    }

    /// The capacities this node's ports ask for on `service`.
    pub fn qos(&self, service: Service) -> TopicQos {
        match self.hunters {
            Some(n) => TopicQos::for_swarm(service, n),
            None => TopicQos::for_service(service),
        }
    }

    /// The scope the node lives in.
    pub fn scope(&self) -> &SwarmScope {
        &self.scope
    }

    /// iceoryx2's unique id of this node (as in [`NodeInfo::id`](super::NodeInfo::id)).
    pub fn id(&self) -> String {
        self.node.id().to_string()
    }

    /// Dead nodes still found (and cleaned or skipped) right after this node was created.
    pub fn startup_cleanup(&self) -> CleanupReport {
        self.startup_cleanup
    }

    /// Removes the stale resources of the swarm's dead nodes now (e.g. the world after a
    /// robot's deadline misses, to free its ports and detect the death).
    pub fn cleanup_dead_nodes(&self) -> CleanupReport {
        self.scope.remove_dead_nodes().unwrap_or_default()
    }

    /// True once SIGINT or SIGTERM was received (with iceoryx2's signal handling enabled).
    /// Reads iceoryx2's signal flag: `Node::wait(0)`, which does the same, also sleeps for
    /// zero seconds, a system call in every robot's tick (BENCHMARKS.md, "A tick's cost: the
    /// tick clock").
    pub fn termination_requested(&self) -> bool {
        self.node.signal_handling_mode() == SignalHandlingMode::HandleTerminationRequests
            && iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
    }

    /// The service name of `service` in this node's swarm.
    pub fn service_name(&self, service: Service) -> Result<String, IpcError> {
        self.scope.service_name(service)
    }

    /// The iceoryx2 node itself, for ports this module does not wrap (the raw-iceoryx2
    /// baselines of the benchmarks).
    pub fn inner(&self) -> &iceoryx2::node::Node<ipc::Service> {
        &self.node
    }
}
