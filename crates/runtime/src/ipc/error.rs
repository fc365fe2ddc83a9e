//! The errors of the transport, each saying when it happens.

use std::path::PathBuf;

use iceoryx2::node::{NodeCreationFailure, NodeListFailure};
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::service::ServiceListError;
use shm_layout::ServiceNameError;

/// Failures of [`crate::ipc`].
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// A swarm id (or a per-robot service's robot id) was refused while building a service name
    /// or a node name.
    #[error("invalid swarm or service name: {0}")]
    InvalidName(#[from] ServiceNameError),

    /// The root directory given to [`SwarmScope::with_root`](crate::ipc::SwarmScope::with_root)
    /// is not usable by iceoryx2 (not absolute, not UTF-8, or too long).
    #[error("iceoryx2 root directory {path:?} is not usable: {reason}")]
    InvalidRoot {
        /// The directory given.
        path: PathBuf,
        /// Why it was refused.
        reason: String,
    },

    /// A name built by this module (node name, service name) was refused by
    /// iceoryx2's own naming rules.
    #[error("iceoryx2 refused the {what} {value:?}: {reason}")]
    Iceoryx2Name {
        /// Which kind of name.
        what: &'static str,
        /// The name.
        value: String,
        /// iceoryx2's reason.
        reason: String,
    },

    /// The iceoryx2 node of this process could not be created (permissions, a corrupted or
    /// foreign-owned iceoryx2 root directory).
    #[error("cannot create the iceoryx2 node {node:?} of swarm {swarm_id:?}: {source}")]
    NodeCreate {
        /// Swarm id.
        swarm_id: String,
        /// Node name asked for.
        node: String,
        /// iceoryx2's failure.
        source: NodeCreationFailure,
    },

    /// The service exists with another payload type, i.e. it was created by a binary of another
    /// message layout (type names carry the layout version) or with another message type.
    #[error(
        "service {service:?} exists with a different payload type than {type_name:?} \
         (another message layout version or a wrong message type); rebuild all processes of the swarm together"
    )]
    IncompatibleLayout {
        /// Service name.
        service: String,
        /// Type name this process asked for (payload, then user header).
        type_name: String,
    },

    /// The service exists but was created with smaller capacities (publishers, subscribers,
    /// nodes, buffer, history) than this process asks for: the processes disagree on the
    /// capacity table.
    #[error("service {service:?} exists with smaller capacities than required: {reason}")]
    CapacityMismatch {
        /// Service name.
        service: String,
        /// The iceoryx2 error naming the capacity.
        reason: String,
    },

    /// A service could not be opened or created for any other reason (permissions, corrupted
    /// service, a creator that crashed mid-creation, still being removed after the retries).
    #[error("cannot open or create the {pattern} service {service:?}: {reason}")]
    OpenService {
        /// Service name.
        service: String,
        /// "publish-subscribe" or "event".
        pattern: &'static str,
        /// iceoryx2's error.
        reason: String,
    },

    /// A port (publisher, subscriber, notifier, listener) could not be created, most often
    /// because the service's maximum number of that port kind is reached.
    #[error("cannot create a {port} on service {service:?}: {reason}")]
    CreatePort {
        /// Service name.
        service: String,
        /// Port kind.
        port: &'static str,
        /// iceoryx2's error.
        reason: String,
    },

    /// No sample memory could be loaned (all loans in use, or a slice longer than the
    /// publisher's maximum with a static allocation strategy).
    #[error("cannot loan a sample on {service:?}: {source}")]
    Loan {
        /// Service name.
        service: String,
        /// iceoryx2's failure.
        source: LoanError,
    },

    /// Sending a sample failed (a connection is broken or corrupted).
    #[error("cannot send on {service:?}: {source}")]
    Send {
        /// Service name.
        service: String,
        /// iceoryx2's failure.
        source: SendError,
    },

    /// The "new sample" notification after a successful send failed; the sample itself was
    /// delivered and can still be polled.
    #[error("sent on {service:?} but could not notify listeners: {source}")]
    Notify {
        /// Service name.
        service: String,
        /// iceoryx2's failure.
        source: NotifierNotifyError,
    },

    /// Receiving failed: too many samples borrowed at once, or a connection to a publisher
    /// could not be established.
    #[error("cannot receive on {service:?}: {source}")]
    Receive {
        /// Service name.
        service: String,
        /// iceoryx2's failure.
        source: ReceiveError,
    },

    /// Blocking on the listener failed for another reason than a signal.
    #[error("cannot wait on {service:?}: {source}")]
    Wait {
        /// Service name.
        service: String,
        /// iceoryx2's failure.
        source: ListenerWaitError,
    },

    /// The swarm's tick clock file ([`crate::ipc::TickClock`]) could not be created or mapped
    /// (`/dev/shm` missing, full or not writable).
    #[error("cannot open the tick clock {path:?}: {reason}")]
    Clock {
        /// The clock file.
        path: PathBuf,
        /// The operating system's reason.
        reason: String,
    },

    /// A signal (SIGINT, SIGTERM) interrupted a blocking wait; the caller should shut down.
    #[error("interrupted by a signal while waiting on {service:?}")]
    Interrupted {
        /// Service name.
        service: String,
    },

    /// Listing the nodes of a swarm failed (permissions, interrupt).
    #[error("cannot list the nodes of swarm {swarm_id:?}: {source}")]
    ListNodes {
        /// Swarm id.
        swarm_id: String,
        /// iceoryx2's failure.
        source: NodeListFailure,
    },

    /// Listing the services of a swarm failed (permissions).
    #[error("cannot list the services of swarm {swarm_id:?}: {source}")]
    ListServices {
        /// Swarm id.
        swarm_id: String,
        /// iceoryx2's failure.
        source: ServiceListError,
    },

    /// A wait strategy's text form is not `auto`, `spin`, `block`, `spin-then-block:<µs>` or
    /// `spin-while-idle:<µs>`.
    #[error(
        "invalid wait strategy {text:?}: expected auto, spin, block, spin-then-block:<microseconds> or spin-while-idle:<microseconds>"
    )]
    InvalidWaitStrategy {
        /// The text given.
        text: String,
    },

    /// The measurement helper (`bench_fanout`) could not start, drive or reap its echo
    /// processes, or they did not answer before the deadline.
    #[error("fan-out benchmark failed: {0}")]
    Bench(String),
}
