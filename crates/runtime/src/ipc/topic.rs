//! Typed publish-subscribe topics, each paired with an event service of the same name.
//!
//! Capacities are explicit ([`TopicQos::for_swarm`]): iceoryx2's defaults (2 publishers, 8
//! subscribers, 20 nodes, buffer 2) would refuse the fifth robot. The numbers that grow with
//! the swarm (the world tick's and the map's subscribers, the robot states' publishers, …)
//! are sized for the swarm's robots when a process that knows the swarm's size
//! ([`SwarmNode::sized_for`]) creates the service, and for [`MAX_ROBOTS`] when a process
//! that does not (`swarm-ctl echo`, an observer) does: iceoryx2 walks every potential
//! connection of a port on each send (a publisher's subscribers, a listener list on each
//! notification), so a world tick sized for 1,024 robots cost a swarm of 4 or 64 a pass over
//! 2,056 connection slots per tick (BENCHMARKS.md, "A tick's cost: the messages"). A process
//! opening an existing service asks only for what a swarm of one robot needs
//! ([`TopicQos::to_open`]), so any process opens the services of a swarm of any size; the
//! numbers that do not grow with the swarm (buffers, history, borrowed samples) must be the
//! same in every process (the creator fixes them; an opener asking for more gets
//! [`IpcError::CapacityMismatch`]), which is why they come from one table. What else grows
//! with the swarm is per port: the world tick's and the map's slices are as long as the swarm
//! and its map (the publisher's `initial_max_slice_len`, fixed at its creation, no
//! reallocation: every reallocation step would multiply the bookkeeping iceoryx2 keeps per
//! connection). Overflow is always the non-blocking kind: a full subscriber buffer loses its
//! oldest sample, and a sender never waits for a receiver (a dead receiver must never stall the
//! world).

use std::fmt::Debug;
use std::time::Instant;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::PortFactory as _;
use iceoryx2::prelude::{AllocationStrategy, BackpressureStrategy, ServiceName, ZeroCopySend, ipc};
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use shm_layout::{MAX_ROBOTS, Service};

use super::IpcError;
use super::clock::ClockWord;
use super::node::SwarmNode;
use super::sender::{Sender, Senders};
use super::wait::{Flow, WaitOutcome, WaitStrategy, Wake, wait_loop, wait_loop_on};

/// Processes beyond the robots that may attach to a topic: world, trainer, recorder,
/// launcher, control clients, and a restarted process overlapping its not-yet-cleaned
/// predecessor.
pub const SPARE_PORTS: usize = 8;

/// Capacities of a topic. The `max_*`, `subscriber_max_buffer`, `history` and
/// `subscriber_max_borrowed` fields are properties of the service and must be the same in
/// every process; `subscriber_buffer`, `publisher_max_loans` and `initial_max_slice_len` are
/// per port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    /// Publishers the service admits.
    pub max_publishers: usize,
    /// Subscribers the service admits.
    pub max_subscribers: usize,
    /// Nodes (processes) that may open the service at once.
    pub max_nodes: usize,
    /// Largest buffer a subscriber may ask for.
    pub subscriber_max_buffer: usize,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed: usize,
    /// Newest samples a publisher keeps for subscribers that connect later (0 = none).
    pub history: usize,
    /// Buffer this process's subscriber asks for (per connected publisher).
    pub subscriber_buffer: usize,
    /// Samples this process's publisher may have loaned at once.
    pub publisher_max_loans: usize,
    /// Initial slice capacity of a slice publisher, in elements; it grows (power of two) when
    /// a longer slice is sent if `grow_slices`, else it is the longest slice the port sends.
    pub initial_max_slice_len: usize,
    /// Whether a slice publisher reallocates for a longer slice (policy weights) or keeps one
    /// segment of `initial_max_slice_len` elements (the tick and the map, whose lengths are
    /// known when the publisher is created). iceoryx2 keeps, per connection, one "in use"
    /// flag per sample for every segment a publisher may ever have (256 with reallocation), so
    /// a fixed segment keeps the per-robot cost of the tick's connections small.
    pub grow_slices: bool,
}

impl TopicQos {
    /// The capacity table of the swarm's services, for a swarm of any size (up to
    /// [`MAX_ROBOTS`] robots): what a process that does not know the swarm's size creates.
    pub const fn for_service(service: Service) -> Self {
        Self::for_swarm(service, MAX_ROBOTS)
    }

    /// The capacity table for a swarm of `hunters` robots (1 to [`MAX_ROBOTS`]; beyond, as
    /// for [`MAX_ROBOTS`]).
    pub const fn for_swarm(service: Service, hunters: usize) -> Self {
        let r = if hunters == 0 || hunters > MAX_ROBOTS {
            MAX_ROBOTS
        } else {
            hunters
        };
        const S: usize = SPARE_PORTS;
        // (publishers, subscribers, max buffer, history, this subscriber's buffer, slice len)
        let (publishers, subscribers, max_buffer, history, buffer, slice) = match service {
            // One world (plus a restarting one); every robot twice (restart overlap) + others.
            // History 1: a (re)started robot gets the current tick at once.
            // The slice is the swarm's slots: its length is set by the world at launch.
            Service::WorldTick => (2, 2 * r + S, 8, 1, 4, 1),
            // Every robot publishes; the world (twice: restart overlap), the launcher and
            // observers (live view, Foxglove, bridge, `swarm-ctl echo`) subscribe; robots
            // never do, so the subscribers do not grow with the swarm.
            Service::RobotState => (2 * r, 2 * S, 8, 0, 4, 0),
            // Published once (slice sized to the map); history keeps it for late joiners.
            Service::Map => (2, 2 * r + S, 2, 1, 2, 1),
            // Trainer and recorder want every tick.
            Service::TargetState => (2, S, 64, 1, 16, 0),
            Service::OracleTarget => (2, 2 * r + S, 4, 1, 2, 0),
            // The trainer must not lose transitions between its polls: 256 ticks of the
            // unpaced swarm outlast a scheduler delay of its receive thread on a loaded host
            // (576 B each: 1.2 MB of shared memory per robot at 8 subscribers; BENCHMARKS.md,
            // "The trainer's receive loop").
            Service::Transition => (2 * r, S, 256, 0, 256, 0),
            // Newest weights in history: a restarted robot gets them at once.
            Service::PolicyWeights { .. } => (2, 4, 2, 1, 2, 16 * 1024),
            Service::ControlRequest => (S, 4, 8, 0, 8, 0),
            Service::ControlReply => (2, S, 8, 0, 8, 0),
            // Newest counts in history: an observer has them as soon as it connects.
            Service::WorldHealth => (2, S, 2, 1, 2, 0),
            // Every process (robots twice) publishes its own; each publisher's newest is in
            // history, and every publisher has its own queue to a subscriber.
            Service::Refusals => (2 * r + S, S, 2, 1, 2, 0),
        };
        Self {
            max_publishers: publishers,
            max_subscribers: subscribers,
            max_nodes: publishers + subscribers,
            subscriber_max_buffer: max_buffer,
            subscriber_max_borrowed: 2,
            history,
            subscriber_buffer: buffer,
            publisher_max_loans: 2,
            initial_max_slice_len: slice,
            grow_slices: !matches!(service, Service::WorldTick | Service::Map),
        }
    }

    /// What a process asks of an existing `service`: no more publishers, subscribers and
    /// nodes than a swarm of one robot needs (a swarm's creator may have sized it for fewer
    /// robots than `self`), the rest as `self`.
    pub const fn to_open(self, service: Service) -> Self {
        let least = Self::for_swarm(service, 1);
        const fn min(a: usize, b: usize) -> usize {
            if a < b { a } else { b }
        }
        Self {
            max_publishers: min(self.max_publishers, least.max_publishers),
            max_subscribers: min(self.max_subscribers, least.max_subscribers),
            max_nodes: min(self.max_nodes, least.max_nodes),
            ..self
        }
    }
}

/// Retries of an open-or-create that met a service being removed or created right now.
const TRANSIENT_RETRIES: usize = 200;
const TRANSIENT_PAUSE: std::time::Duration = std::time::Duration::from_millis(5);

enum OpenFailure {
    Transient(String),
    Final(IpcError),
}

fn classify_pubsub(
    e: PublishSubscribeOpenOrCreateError,
    service: &str,
    type_name: &str,
) -> OpenFailure {
    use PublishSubscribeCreateError as C;
    use PublishSubscribeOpenError as O;
    use PublishSubscribeOpenOrCreateError as E;
    match e {
        E::PublishSubscribeOpenError(O::IncompatibleTypes) => {
            OpenFailure::Final(IpcError::IncompatibleLayout {
                service: service.to_string(),
                type_name: type_name.to_string(),
            })
        }
        E::PublishSubscribeOpenError(
            O::DoesNotSupportRequestedMinBufferSize
            | O::DoesNotSupportRequestedMinHistorySize
            | O::DoesNotSupportRequestedMinSubscriberBorrowedSamples
            | O::DoesNotSupportRequestedAmountOfPublishers
            | O::DoesNotSupportRequestedAmountOfSubscribers
            | O::DoesNotSupportRequestedAmountOfNodes
            | O::IncompatibleOverflowBehavior,
        ) => OpenFailure::Final(IpcError::CapacityMismatch {
            service: service.to_string(),
            reason: format!("{e:?}"),
        }),
        E::SystemInFlux
        | E::PublishSubscribeOpenError(O::IsMarkedForDestruction | O::DoesNotExist)
        | E::PublishSubscribeCreateError(C::IsBeingCreatedByAnotherInstance | C::AlreadyExists) => {
            OpenFailure::Transient(format!("{e:?}"))
        }
        other => OpenFailure::Final(IpcError::OpenService {
            service: service.to_string(),
            pattern: "publish-subscribe",
            reason: format!("{other:?}"),
        }),
    }
}

fn classify_event(e: EventOpenOrCreateError, service: &str) -> OpenFailure {
    use EventCreateError as C;
    use EventOpenError as O;
    use EventOpenOrCreateError as E;
    match e {
        E::EventOpenError(
            O::DoesNotSupportRequestedAmountOfNotifiers
            | O::DoesNotSupportRequestedAmountOfListeners
            | O::DoesNotSupportRequestedAmountOfNodes
            | O::DoesNotSupportRequestedMaxEventId,
        ) => OpenFailure::Final(IpcError::CapacityMismatch {
            service: service.to_string(),
            reason: format!("{e:?}"),
        }),
        E::SystemInFlux
        | E::EventOpenError(O::IsMarkedForDestruction | O::DoesNotExist)
        | E::EventCreateError(C::IsBeingCreatedByAnotherInstance | C::AlreadyExists) => {
            OpenFailure::Transient(format!("{e:?}"))
        }
        other => OpenFailure::Final(IpcError::OpenService {
            service: service.to_string(),
            pattern: "event",
            reason: format!("{other:?}"),
        }),
    }
}

/// Runs `attempt` until it succeeds, fails for good, or the transient retries run out.
fn with_retries<T>(
    service: &str,
    pattern: &'static str,
    mut attempt: impl FnMut() -> Result<T, OpenFailure>,
) -> Result<T, IpcError> {
    let mut last = String::new();
    for _ in 0..TRANSIENT_RETRIES {
        match attempt() {
            Ok(v) => return Ok(v),
            Err(OpenFailure::Final(e)) => return Err(e),
            Err(OpenFailure::Transient(reason)) => {
                last = reason;
                std::thread::sleep(TRANSIENT_PAUSE);
            }
        }
    }
    Err(IpcError::OpenService {
        service: service.to_string(),
        pattern,
        reason: format!("still {last} after {TRANSIENT_RETRIES} attempts"),
    })
}

fn open_event(
    node: &SwarmNode,
    name: &ServiceName,
    service: Service,
    qos: &TopicQos,
) -> Result<EventFactory<ipc::Service>, IpcError> {
    let open = qos.to_open(service);
    let builder = |q: &TopicQos| {
        node.inner()
            .service_builder(name)
            .event()
            .max_notifiers(q.max_publishers)
            .max_listeners(q.max_subscribers)
            .max_nodes(q.max_nodes)
    };
    with_retries(name.as_str(), "event", || {
        match builder(&open).open() {
            Ok(f) => Ok(f),
            Err(EventOpenError::DoesNotExist) => builder(qos)
                .create()
                .map_err(EventOpenOrCreateError::EventCreateError),
            Err(e) => Err(EventOpenOrCreateError::EventOpenError(e)),
        }
        .map_err(|e| classify_event(e, name.as_str()))
    })
}

/// Opens `service`'s publish-subscribe service asking for `open` (see
/// [`TopicQos::to_open`]), or creates it with `create` when it does not exist.
fn open_or_create_pubsub<F>(
    open: impl FnOnce() -> Result<F, PublishSubscribeOpenError>,
    create: impl FnOnce() -> Result<F, PublishSubscribeCreateError>,
) -> Result<F, PublishSubscribeOpenOrCreateError> {
    match open() {
        Ok(f) => Ok(f),
        Err(PublishSubscribeOpenError::DoesNotExist) => {
            create().map_err(PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError)
        }
        Err(e) => Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(e)),
    }
}

fn port_error(service: &str, port: &'static str, e: impl Debug) -> IpcError {
    IpcError::CreatePort {
        service: service.to_string(),
        port,
        reason: format!("{e:?}"),
    }
}

/// Type name as iceoryx2 compares it, for error messages.
fn type_name_of<T: ZeroCopySend + ?Sized>() -> String {
    // SAFETY: reading a type name has no precondition; the trait is unsafe to implement only.
    unsafe { <T as ZeroCopySend>::type_name() }.to_string()
}

/// Applies the service-level QoS shared by fixed-size and slice topics.
macro_rules! pubsub_builder {
    ($node:expr, $name:expr, $qos:expr, $payload:ty, $header:ty) => {
        $node
            .inner()
            .service_builder($name)
            .publish_subscribe::<$payload>()
            .user_header::<$header>()
            .max_publishers($qos.max_publishers)
            .max_subscribers($qos.max_subscribers)
            .max_nodes($qos.max_nodes)
            .subscriber_max_buffer_size($qos.subscriber_max_buffer)
            .subscriber_max_borrowed_samples($qos.subscriber_max_borrowed)
            .history_size($qos.history)
            .enable_safe_overflow(true)
    };
}

/// Which publisher port sent a sample: lets a process that both publishes and subscribes a
/// topic (the multi-host bridge) recognise, and skip, the samples it sent itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PortOrigin(pub(crate) iceoryx2::identifiers::UniquePublisherId);

/// Sends fixed-size `T` samples on one topic and wakes its receivers.
#[derive(Debug)]
pub struct TopicPublisher<T: Debug + ZeroCopySend + 'static> {
    name: String,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Debug + Copy + ZeroCopySend + 'static> TopicPublisher<T> {
    /// Copies `value` into shared memory, delivers it to every subscriber and notifies their
    /// listeners. Returns the number of subscribers it reached. Never blocks.
    pub fn send(&self, value: &T) -> Result<usize, IpcError> {
        let reached = self
            .publisher
            .send_copy(*value)
            .map_err(|source| IpcError::Send {
                service: self.name.clone(),
                source,
            })?;
        self.notify()?;
        Ok(reached)
    }

    /// Lets `fill` write the sample in place in shared memory (no copy of a large message),
    /// starting from `T::default()`, then sends and notifies as [`TopicPublisher::send`].
    pub fn send_with(&self, fill: impl FnOnce(&mut T)) -> Result<usize, IpcError>
    where
        T: Default,
    {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|source| IpcError::Loan {
                service: self.name.clone(),
                source,
            })?
            .write_payload(T::default());
        fill(sample.payload_mut());
        let reached = sample.send().map_err(|source| IpcError::Send {
            service: self.name.clone(),
            source,
        })?;
        self.notify()?;
        Ok(reached)
    }

    /// Connects subscribers that appeared since the last send and delivers the history to
    /// them (a publisher that sends rarely, e.g. the map, calls this periodically).
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.publisher
            .update_connections()
            .map_err(|e| IpcError::Send {
                service: self.name.clone(),
                source: iceoryx2::port::SendError::ConnectionError(e),
            })?;
        self.notify()
    }

    /// The service name.
    pub fn service_name(&self) -> &str {
        &self.name
    }

    /// The id this port stamps on every sample it sends.
    pub fn origin(&self) -> PortOrigin {
        PortOrigin(self.publisher.id())
    }

    fn notify(&self) -> Result<(), IpcError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|source| IpcError::Notify {
                service: self.name.clone(),
                source,
            })
    }
}

/// Receives fixed-size `T` samples of one topic.
#[derive(Debug)]
pub struct TopicSubscriber<T: Debug + ZeroCopySend + 'static> {
    name: String,
    factory: PubSubFactory<ipc::Service, T, ()>,
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
    senders: Senders,
}

impl<T: Debug + Copy + ZeroCopySend + 'static> TopicSubscriber<T> {
    /// Takes the oldest queued sample, if any. Never blocks.
    pub fn try_receive(&self) -> Result<Option<T>, IpcError> {
        Ok(self.take()?.map(|s| *s.payload()))
    }

    /// Hands every queued sample, oldest first, to `on_sample` until it says
    /// [`Flow::Stop`]; returns how many it was given. Never blocks.
    pub fn drain(&self, mut on_sample: impl FnMut(&T) -> Flow) -> Result<usize, IpcError> {
        let mut n = 0;
        while let Some(sample) = self.take()? {
            n += 1;
            if on_sample(sample.payload()) == Flow::Stop {
                break;
            }
        }
        Ok(n)
    }

    /// Hands samples, oldest first, to `on_sample` as they arrive, waiting between them with
    /// `strategy`, until `on_sample` returns [`Flow::Stop`] ([`WaitOutcome::Done`]) or
    /// `deadline` passes ([`WaitOutcome::DeadlineReached`]). The world's "wait for every live
    /// robot's state of tick t" is one call.
    pub fn receive_until(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        mut on_sample: impl FnMut(&T) -> Flow,
    ) -> Result<WaitOutcome, IpcError> {
        wait_loop(&self.listener, &self.name, deadline, strategy, || {
            while let Some(sample) = self.take()? {
                if on_sample(sample.payload()) == Flow::Stop {
                    return Ok(true);
                }
            }
            Ok(false)
        })
    }

    /// How many publishers the service has now.
    pub fn publishers(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// As [`TopicSubscriber::receive_until`], also handing over the process that published
    /// each sample ([`Sender`]).
    pub fn receive_until_from(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        on_sample: impl FnMut(&T, Sender) -> Flow,
    ) -> Result<WaitOutcome, IpcError> {
        self.receive_until_from_on(deadline, strategy, None, on_sample)
    }

    /// As [`TopicSubscriber::receive_until_from`], sleeping on `clock` (a word of the
    /// swarm's tick clock that every sender raises after sending) instead of the topic's
    /// listener when one is given.
    pub fn receive_until_from_on(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        clock: Option<ClockWord<'_>>,
        mut on_sample: impl FnMut(&T, Sender) -> Flow,
    ) -> Result<WaitOutcome, IpcError> {
        wait_loop_on(self.wake(clock), &self.name, deadline, strategy, || {
            while let Some(sample) = self.take()? {
                let from = self.sender_of(sample.header().publisher_id());
                if on_sample(sample.payload(), from) == Flow::Stop {
                    return Ok(true);
                }
            }
            Ok(false)
        })
    }

    /// As [`TopicSubscriber::drain`], also handing over each sample's [`Sender`].
    pub fn drain_from(
        &self,
        mut on_sample: impl FnMut(&T, Sender) -> Flow,
    ) -> Result<usize, IpcError> {
        let mut n = 0;
        while let Some(sample) = self.take()? {
            n += 1;
            let from = self.sender_of(sample.header().publisher_id());
            if on_sample(sample.payload(), from) == Flow::Stop {
                break;
            }
        }
        Ok(n)
    }

    /// Waits until a sample that `admit` accepts is queued (or `deadline`), drains the queue
    /// and returns the newest accepted one; every sample is offered to `admit`, oldest first,
    /// so a flood of refused samples never hides an accepted one.
    pub fn receive_latest_admitted_until(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        mut admit: impl FnMut(&T, Sender) -> bool,
    ) -> Result<Option<T>, IpcError> {
        let mut latest = None;
        wait_loop(&self.listener, &self.name, deadline, strategy, || {
            while let Some(sample) = self.take()? {
                let from = self.sender_of(sample.header().publisher_id());
                if admit(sample.payload(), from) {
                    latest = Some(*sample.payload());
                }
            }
            Ok(latest.is_some())
        })?;
        Ok(latest)
    }

    fn sender_of(&self, id: iceoryx2::identifiers::UniquePublisherId) -> Sender {
        self.senders
            .of(id, |f| self.factory.dynamic_config().list_publishers(f))
    }

    fn wake<'a>(&'a self, clock: Option<ClockWord<'a>>) -> Wake<'a> {
        clock.map_or(Wake::Listener(&self.listener), Wake::Clock)
    }

    /// Waits until at least one sample is queued, then drains the queue and returns the
    /// newest; `None` if `deadline` passed first. A robot waiting for "the current tick" uses
    /// this, so that a backlog never makes it answer an old tick.
    pub fn receive_latest_until(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
    ) -> Result<Option<T>, IpcError> {
        let mut latest = None;
        wait_loop(&self.listener, &self.name, deadline, strategy, || {
            while let Some(sample) = self.take()? {
                latest = Some(*sample.payload());
            }
            Ok(latest.is_some())
        })?;
        Ok(latest)
    }

    /// The service name.
    pub fn service_name(&self) -> &str {
        &self.name
    }

    fn take(&self) -> Result<Option<iceoryx2::sample::Sample<ipc::Service, T, ()>>, IpcError> {
        self.subscriber
            .receive()
            .map_err(|source| IpcError::Receive {
                service: self.name.clone(),
                source,
            })
    }
}

/// Sends variable-length `[T]` samples with a `H` user header (the map's obstacles, policy
/// weights) and wakes the receivers.
#[derive(Debug)]
pub struct SlicePublisher<T, H>
where
    T: Debug + ZeroCopySend + 'static,
    H: Debug + ZeroCopySend + 'static,
{
    name: String,
    factory: PubSubFactory<ipc::Service, [T], H>,
    publisher: Publisher<ipc::Service, [T], H>,
    notifier: Notifier<ipc::Service>,
    /// The longest slice the port can send (`None`: it grows).
    max_len: Option<usize>,
    /// The service's subscribers at the last [`SlicePublisher::update_connections`].
    subscribers: std::cell::Cell<usize>,
}

impl<T, H> SlicePublisher<T, H>
where
    T: Debug + Copy + ZeroCopySend + 'static,
    H: Debug + Copy + Default + ZeroCopySend + 'static,
{
    /// Whether a slice of `len` elements can be sent: always for a growing port, up to the
    /// length it was created with otherwise (a longer one fails with [`IpcError::Loan`]).
    pub fn fits(&self, len: usize) -> bool {
        self.max_len.is_none_or(|max| len <= max)
    }

    /// Sends `header` and a copy of `items` as one sample, then notifies. Returns the number
    /// of subscribers reached.
    pub fn send(&self, header: &H, items: &[T]) -> Result<usize, IpcError> {
        let reached = self.send_quiet(header, items)?;
        self.notify()?;
        Ok(reached)
    }

    /// As [`SlicePublisher::send`] without waking anyone: the sample is queued for every
    /// subscriber and found at its next poll or after [`SlicePublisher::notify`] (the fan-out
    /// benchmark times the two apart).
    pub fn send_quiet(&self, header: &H, items: &[T]) -> Result<usize, IpcError> {
        let mut sample = self
            .publisher
            .loan_slice_uninit(items.len())
            .map_err(|source| IpcError::Loan {
                service: self.name.clone(),
                source,
            })?;
        *sample.user_header_mut() = *header;
        let sample = sample.write_from_slice(items);
        sample.send().map_err(|source| IpcError::Send {
            service: self.name.clone(),
            source,
        })
    }

    /// Wakes every listener of the topic's event service (one iceoryx2 notification per
    /// listener not already notified); returns how many were notified.
    pub fn notify(&self) -> Result<usize, IpcError> {
        self.notifier.notify().map_err(|source| IpcError::Notify {
            service: self.name.clone(),
            source,
        })
    }

    /// The id this port stamps on every sample it sends.
    pub fn origin(&self) -> PortOrigin {
        PortOrigin(self.publisher.id())
    }

    /// Connects new subscribers and delivers the history (the map) to them, and notifies the
    /// listeners if the service's subscribers changed since the last call. Only then: the
    /// world calls this every 20 ms while it waits, and a notification wakes every listener
    /// that blocked (at N = 256 these wake-ups were 40 % of the world's time, BENCHMARKS.md,
    /// "A tick's cost: the tick clock").
    pub fn update_connections(&self) -> Result<(), IpcError> {
        // Counted before connecting: a subscriber that appears in between is connected now
        // and notified at the next call.
        let subscribers = self.factory.dynamic_config().number_of_subscribers();
        self.publisher
            .update_connections()
            .map_err(|e| IpcError::Send {
                service: self.name.clone(),
                source: iceoryx2::port::SendError::ConnectionError(e),
            })?;
        if self.subscribers.replace(subscribers) == subscribers {
            return Ok(());
        }
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|source| IpcError::Notify {
                service: self.name.clone(),
                source,
            })
    }

    /// The service name.
    pub fn service_name(&self) -> &str {
        &self.name
    }
}

/// Receives variable-length `[T]` samples with a `H` user header.
#[derive(Debug)]
pub struct SliceSubscriber<T, H>
where
    T: Debug + ZeroCopySend + 'static,
    H: Debug + ZeroCopySend + 'static,
{
    name: String,
    factory: PubSubFactory<ipc::Service, [T], H>,
    subscriber: Subscriber<ipc::Service, [T], H>,
    listener: Listener<ipc::Service>,
    senders: Senders,
}

impl<T, H> SliceSubscriber<T, H>
where
    T: Debug + Copy + ZeroCopySend + 'static,
    H: Debug + Copy + ZeroCopySend + 'static,
{
    /// Hands every queued sample to `on_sample` (header, items) until it says
    /// [`Flow::Stop`]. Never blocks.
    pub fn drain(&self, mut on_sample: impl FnMut(&H, &[T]) -> Flow) -> Result<usize, IpcError> {
        let mut n = 0;
        while let Some(sample) = self.take()? {
            n += 1;
            if on_sample(sample.user_header(), sample.payload()) == Flow::Stop {
                break;
            }
        }
        Ok(n)
    }

    /// As [`SliceSubscriber::drain`], also handing over each sample's [`Sender`].
    pub fn drain_from(
        &self,
        mut on_sample: impl FnMut(&H, &[T], Sender) -> Flow,
    ) -> Result<usize, IpcError> {
        let mut n = 0;
        while let Some(sample) = self.take()? {
            n += 1;
            let from = self.sender_of(sample.header().publisher_id());
            if on_sample(sample.user_header(), sample.payload(), from) == Flow::Stop {
                break;
            }
        }
        Ok(n)
    }

    /// How many publishers the service has now.
    pub fn publishers(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// Hands samples (header, items, [`Sender`]), oldest first, to `on_sample` as they arrive
    /// until it returns [`Flow::Stop`] or `deadline` passes, as
    /// [`TopicSubscriber::receive_until_from`] does.
    pub fn receive_until_from(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        mut on_sample: impl FnMut(&H, &[T], Sender) -> Flow,
    ) -> Result<WaitOutcome, IpcError> {
        wait_loop(&self.listener, &self.name, deadline, strategy, || {
            while let Some(sample) = self.take()? {
                let from = self.sender_of(sample.header().publisher_id());
                if on_sample(sample.user_header(), sample.payload(), from) == Flow::Stop {
                    return Ok(true);
                }
            }
            Ok(false)
        })
    }

    /// Waits until a sample that `admit` accepts is queued (or `deadline`), drains the queue
    /// and returns a copy of the newest accepted one.
    pub fn receive_latest_admitted_until(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        admit: impl FnMut(&H, &[T], Sender) -> bool,
    ) -> Result<Option<(H, Vec<T>)>, IpcError> {
        self.receive_latest_admitted_until_on(deadline, strategy, None, admit)
    }

    /// As [`SliceSubscriber::receive_latest_admitted_until`], sleeping on `clock` (a word of
    /// the swarm's tick clock that the sender raises after sending) instead of the topic's
    /// listener when one is given.
    pub fn receive_latest_admitted_until_on(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        clock: Option<ClockWord<'_>>,
        admit: impl FnMut(&H, &[T], Sender) -> bool,
    ) -> Result<Option<(H, Vec<T>)>, IpcError> {
        let mut items = Vec::new();
        Ok(self
            .receive_latest_admitted_into_on(deadline, strategy, clock, &mut items, admit)?
            .map(|h| (h, items)))
    }

    /// As [`SliceSubscriber::receive_latest_admitted_until_on`], copying the newest accepted
    /// sample's items into `items` (its allocation reused: a robot reads a tick of N slots
    /// every tick) and returning its header; `items` is left as it was when none is accepted.
    pub fn receive_latest_admitted_into_on(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
        clock: Option<ClockWord<'_>>,
        items: &mut Vec<T>,
        mut admit: impl FnMut(&H, &[T], Sender) -> bool,
    ) -> Result<Option<H>, IpcError> {
        let mut latest = None;
        let wake = clock.map_or(Wake::Listener(&self.listener), Wake::Clock);
        wait_loop_on(wake, &self.name, deadline, strategy, || {
            while let Some(sample) = self.take()? {
                let from = self.sender_of(sample.header().publisher_id());
                if admit(sample.user_header(), sample.payload(), from) {
                    latest = Some(*sample.user_header());
                    items.clear();
                    items.extend_from_slice(sample.payload());
                }
            }
            Ok(latest.is_some())
        })?;
        Ok(latest)
    }

    /// Waits until at least one sample is queued (or `deadline`), drains the queue and returns
    /// a copy of the newest.
    pub fn receive_latest_until(
        &self,
        deadline: Instant,
        strategy: WaitStrategy,
    ) -> Result<Option<(H, Vec<T>)>, IpcError> {
        let mut latest = None;
        wait_loop(&self.listener, &self.name, deadline, strategy, || {
            while let Some(sample) = self.take()? {
                latest = Some((*sample.user_header(), sample.payload().to_vec()));
            }
            Ok(latest.is_some())
        })?;
        Ok(latest)
    }

    /// The service name.
    pub fn service_name(&self) -> &str {
        &self.name
    }

    fn sender_of(&self, id: iceoryx2::identifiers::UniquePublisherId) -> Sender {
        self.senders
            .of(id, |f| self.factory.dynamic_config().list_publishers(f))
    }

    #[allow(clippy::type_complexity)]
    fn take(&self) -> Result<Option<iceoryx2::sample::Sample<ipc::Service, [T], H>>, IpcError> {
        self.subscriber
            .receive()
            .map_err(|source| IpcError::Receive {
                service: self.name.clone(),
                source,
            })
    }
}

impl SwarmNode {
    /// A publisher of fixed-size `T` on `service`, with the swarm's capacity table.
    pub fn publisher<T>(&self, service: Service) -> Result<TopicPublisher<T>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
    {
        self.publisher_with_qos(service, self.qos(service))
    }

    /// A publisher with explicit capacities (service-level fields must match every other
    /// process of the swarm).
    pub fn publisher_with_qos<T>(
        &self,
        service: Service,
        qos: TopicQos,
    ) -> Result<TopicPublisher<T>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
    {
        let name = self.scope().iceoryx_service_name(service)?;
        let type_name = type_name_of::<T>();
        let factory = with_retries(name.as_str(), "publish-subscribe", || {
            let open = qos.to_open(service);
            open_or_create_pubsub(
                || pubsub_builder!(self, &name, open, T, ()).open(),
                || pubsub_builder!(self, &name, qos, T, ()).create(),
            )
            .map_err(|e| classify_pubsub(e, name.as_str(), &type_name))
        })?;
        let events = open_event(self, &name, service, &qos)?;
        let publisher = factory
            .publisher_builder()
            .max_loaned_samples(qos.publisher_max_loans)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| port_error(name.as_str(), "publisher", e))?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| port_error(name.as_str(), "notifier", e))?;
        Ok(TopicPublisher {
            name: name.as_str().to_string(),
            publisher,
            notifier,
        })
    }

    /// A subscriber of fixed-size `T` on `service`, with the swarm's capacity table.
    pub fn subscriber<T>(&self, service: Service) -> Result<TopicSubscriber<T>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
    {
        self.subscriber_with_qos(service, self.qos(service))
    }

    /// A subscriber with explicit capacities (e.g. a larger `subscriber_buffer` for a
    /// recorder, up to `subscriber_max_buffer`).
    pub fn subscriber_with_qos<T>(
        &self,
        service: Service,
        qos: TopicQos,
    ) -> Result<TopicSubscriber<T>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
    {
        let name = self.scope().iceoryx_service_name(service)?;
        let type_name = type_name_of::<T>();
        let factory = with_retries(name.as_str(), "publish-subscribe", || {
            let open = qos.to_open(service);
            open_or_create_pubsub(
                || pubsub_builder!(self, &name, open, T, ()).open(),
                || pubsub_builder!(self, &name, qos, T, ()).create(),
            )
            .map_err(|e| classify_pubsub(e, name.as_str(), &type_name))
        })?;
        let events = open_event(self, &name, service, &qos)?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(qos.subscriber_buffer)
            .create()
            .map_err(|e| port_error(name.as_str(), "subscriber", e))?;
        let listener = events
            .listener_builder()
            .create()
            .map_err(|e| port_error(name.as_str(), "listener", e))?;
        Ok(TopicSubscriber {
            name: name.as_str().to_string(),
            factory,
            subscriber,
            listener,
            senders: Senders::default(),
        })
    }

    /// A publisher of `[T]` slices with user header `H` on `service`, with the swarm's
    /// capacity table: for a service whose slices grow (the weights); the tick and the map
    /// (fixed length, [`TopicQos::grow_slices`] false) take
    /// [`SwarmNode::slice_publisher_sized`].
    pub fn slice_publisher<T, H>(&self, service: Service) -> Result<SlicePublisher<T, H>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
        H: Debug + Copy + Default + ZeroCopySend + 'static,
    {
        self.slice_publisher_with_qos(service, self.qos(service))
    }

    /// A publisher of `[T]` slices of at most `max_len` elements (the tick: the swarm's size;
    /// the map: its obstacle count), with the swarm's capacity table otherwise.
    pub fn slice_publisher_sized<T, H>(
        &self,
        service: Service,
        max_len: usize,
    ) -> Result<SlicePublisher<T, H>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
        H: Debug + Copy + Default + ZeroCopySend + 'static,
    {
        let qos = TopicQos {
            initial_max_slice_len: max_len.max(1),
            ..self.qos(service)
        };
        self.slice_publisher_with_qos(service, qos)
    }

    /// A slice publisher with explicit capacities.
    pub fn slice_publisher_with_qos<T, H>(
        &self,
        service: Service,
        qos: TopicQos,
    ) -> Result<SlicePublisher<T, H>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
        H: Debug + Copy + Default + ZeroCopySend + 'static,
    {
        let name = self.scope().iceoryx_service_name(service)?;
        let type_name = format!("[{}] + {}", type_name_of::<T>(), type_name_of::<H>());
        let factory = with_retries(name.as_str(), "publish-subscribe", || {
            let open = qos.to_open(service);
            open_or_create_pubsub(
                || pubsub_builder!(self, &name, open, [T], H).open(),
                || pubsub_builder!(self, &name, qos, [T], H).create(),
            )
            .map_err(|e| classify_pubsub(e, name.as_str(), &type_name))
        })?;
        let events = open_event(self, &name, service, &qos)?;
        let publisher = factory
            .publisher_builder()
            .max_loaned_samples(qos.publisher_max_loans)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .initial_max_slice_len(qos.initial_max_slice_len.max(1))
            .allocation_strategy(if qos.grow_slices {
                AllocationStrategy::PowerOfTwo
            } else {
                AllocationStrategy::Static
            })
            .create()
            .map_err(|e| port_error(name.as_str(), "publisher", e))?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| port_error(name.as_str(), "notifier", e))?;
        Ok(SlicePublisher {
            name: name.as_str().to_string(),
            factory,
            publisher,
            notifier,
            max_len: (!qos.grow_slices).then_some(qos.initial_max_slice_len.max(1)),
            subscribers: std::cell::Cell::new(usize::MAX),
        })
    }

    /// A subscriber of `[T]` slices with user header `H` on `service`.
    pub fn slice_subscriber<T, H>(
        &self,
        service: Service,
    ) -> Result<SliceSubscriber<T, H>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
        H: Debug + Copy + ZeroCopySend + 'static,
    {
        self.slice_subscriber_with_qos(service, self.qos(service))
    }

    /// A slice subscriber with explicit capacities.
    pub fn slice_subscriber_with_qos<T, H>(
        &self,
        service: Service,
        qos: TopicQos,
    ) -> Result<SliceSubscriber<T, H>, IpcError>
    where
        T: Debug + Copy + ZeroCopySend + 'static,
        H: Debug + Copy + ZeroCopySend + 'static,
    {
        let name = self.scope().iceoryx_service_name(service)?;
        let type_name = format!("[{}] + {}", type_name_of::<T>(), type_name_of::<H>());
        let factory = with_retries(name.as_str(), "publish-subscribe", || {
            let open = qos.to_open(service);
            open_or_create_pubsub(
                || pubsub_builder!(self, &name, open, [T], H).open(),
                || pubsub_builder!(self, &name, qos, [T], H).create(),
            )
            .map_err(|e| classify_pubsub(e, name.as_str(), &type_name))
        })?;
        let events = open_event(self, &name, service, &qos)?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(qos.subscriber_buffer)
            .create()
            .map_err(|e| port_error(name.as_str(), "subscriber", e))?;
        let listener = events
            .listener_builder()
            .create()
            .map_err(|e| port_error(name.as_str(), "listener", e))?;
        Ok(SliceSubscriber {
            name: name.as_str().to_string(),
            factory,
            subscriber,
            listener,
            senders: Senders::default(),
        })
    }
}
