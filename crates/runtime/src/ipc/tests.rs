//! Transport tests over real iceoryx2 shared memory. Each test has its own swarm id (pid,
//! counter, test name) and its own iceoryx2 root directory, every wait is bounded, and no
//! test asserts a duration.

use std::path::Path;
use std::process::{Command, Stdio};

use std::time::{Duration, Instant};

use iceoryx2::prelude::ZeroCopySend;
use proptest::prelude::*;
use shm_layout::header::SENDER_WORLD;
use shm_layout::{
    Header, MAX_ROBOTS, MapInfo, Obstacle, PolicyWeights, RobotSlot, RobotState, Service,
    WorldTick, service_name,
};

use super::testing::TestSwarm;
use super::*;

fn soon() -> Instant {
    Instant::now() + Duration::from_secs(5)
}

fn tick(n: u64) -> WorldTick {
    WorldTick {
        header: Header::new(SENDER_WORLD, 0, n, monotonic_ns()),
        tick: n,
        robot_count: 1,
        ..WorldTick::default()
    }
}

#[test]
fn a_sample_travels_and_wakes_a_blocked_receiver() {
    let swarm = TestSwarm::new("travel");
    {
        let world = SwarmNode::create(&swarm.scope, "world").expect("node");
        let robot = SwarmNode::create(&swarm.scope, "robot-0").expect("node");
        let ticks = world
            .publisher::<WorldTick>(Service::WorldTick)
            .expect("pub");
        let sub = robot
            .subscriber::<WorldTick>(Service::WorldTick)
            .expect("sub");
        for strategy in [
            WaitStrategy::Spin,
            WaitStrategy::Block,
            WaitStrategy::SpinThenBlock {
                spin: Duration::from_micros(10),
            },
        ] {
            let n = ticks.send(&tick(7)).expect("send");
            assert_eq!(n, 1);
            let got = sub
                .receive_latest_until(soon(), strategy)
                .expect("receive")
                .expect("a tick before the deadline");
            assert_eq!(got.tick, 7);
            assert_eq!(got.header.layout_version, shm_layout::LAYOUT_VERSION);
        }
    }
    swarm.assert_empty();
}

#[test]
fn receive_gives_up_at_the_deadline_with_every_strategy() {
    let swarm = TestSwarm::new("deadline");
    {
        let node = SwarmNode::create(&swarm.scope, "lonely").expect("node");
        let sub = node
            .subscriber::<RobotState>(Service::RobotState)
            .expect("sub");
        for strategy in [
            WaitStrategy::Spin,
            WaitStrategy::Block,
            WaitStrategy::SpinThenBlock {
                spin: Duration::from_micros(100),
            },
        ] {
            let deadline = Instant::now() + Duration::from_millis(20);
            let outcome = sub
                .receive_until(deadline, strategy, |_| Flow::Continue)
                .expect("receive");
            assert_eq!(outcome, WaitOutcome::DeadlineReached);
            assert!(Instant::now() >= deadline);
        }
    }
    swarm.assert_empty();
}

#[test]
fn clean_drop_leaves_nothing_of_the_swarm() {
    let swarm = TestSwarm::new("clean-drop");
    {
        let node = SwarmNode::create(&swarm.scope, "world").expect("node");
        let ticks = node
            .publisher::<WorldTick>(Service::WorldTick)
            .expect("pub");
        let tick_sub = node
            .subscriber::<WorldTick>(Service::WorldTick)
            .expect("sub");
        let states = node
            .publisher::<RobotState>(Service::RobotState)
            .expect("pub");
        let map = node
            .slice_publisher_sized::<Obstacle, MapInfo>(Service::Map, 3)
            .expect("map pub");
        let map_sub = node
            .slice_subscriber::<Obstacle, MapInfo>(Service::Map)
            .expect("map sub");
        let weights = node
            .slice_publisher::<f32, PolicyWeights>(Service::PolicyWeights { robot_id: 3 })
            .expect("weights pub");
        ticks.send(&tick(1)).expect("send");
        states.send(&RobotState::default()).expect("send");
        map.send(&MapInfo::default(), &[Obstacle::default(); 3])
            .expect("send map");
        weights
            .send(&PolicyWeights::default(), &vec![0.5f32; 20_000])
            .expect("send weights longer than the initial slice");
        assert_eq!(
            tick_sub
                .receive_latest_until(soon(), WaitStrategy::Block)
                .expect("receive")
                .map(|t| t.tick),
            Some(1)
        );
        let (_, obstacles) = map_sub
            .receive_latest_until(soon(), WaitStrategy::Block)
            .expect("receive")
            .expect("map");
        assert_eq!(obstacles.len(), 3);

        let nodes = swarm.scope.list_nodes().expect("nodes");
        assert_eq!(nodes.len(), 1, "{nodes:?}");
        assert_eq!(nodes[0].liveness, NodeLiveness::Alive);
        assert_eq!(nodes[0].name, "world");
        assert_eq!(nodes[0].pid, Some(std::process::id() as i32));
        let services = swarm.scope.list_services().expect("services");
        // Four topics, each a publish-subscribe and an event service.
        assert_eq!(services.len(), 8, "{services:?}");
        let prefix = format!(
            "hfc/{}/v{}/",
            swarm.scope.swarm_id(),
            shm_layout::LAYOUT_VERSION
        );
        assert!(
            services.iter().all(|s| s.name.starts_with(&prefix)),
            "{services:?}"
        );
    }
    swarm.assert_empty();
}

#[test]
fn two_swarms_in_parallel_do_not_see_each_other() {
    // Both under one iceoryx2 root, as every swarm on a machine is: apart only by name.
    let a = TestSwarm::new("pair-a");
    let b = a.beside("pair-b");
    {
        let node_a = SwarmNode::create(&a.scope, "world").expect("node a");
        let node_b = SwarmNode::create(&b.scope, "world").expect("node b");
        let pub_a = node_a
            .publisher::<WorldTick>(Service::WorldTick)
            .expect("pub");
        let pub_b = node_b
            .publisher::<WorldTick>(Service::WorldTick)
            .expect("pub");
        let sub_a = node_a
            .subscriber::<WorldTick>(Service::WorldTick)
            .expect("sub");
        let sub_b = node_b
            .subscriber::<WorldTick>(Service::WorldTick)
            .expect("sub");
        assert_eq!(
            pub_a.send(&tick(1)).expect("send"),
            1,
            "only swarm a's subscriber"
        );
        assert_eq!(
            pub_b.send(&tick(2)).expect("send"),
            1,
            "only swarm b's subscriber"
        );
        let mut seen_a = Vec::new();
        sub_a
            .drain(|t| {
                seen_a.push(t.tick);
                Flow::Continue
            })
            .expect("drain");
        let mut seen_b = Vec::new();
        sub_b
            .drain(|t| {
                seen_b.push(t.tick);
                Flow::Continue
            })
            .expect("drain");
        assert_eq!(seen_a, [1]);
        assert_eq!(seen_b, [2]);

        let nodes_a = a.scope.list_nodes().expect("nodes");
        assert_eq!(
            nodes_a.iter().map(|n| n.id.clone()).collect::<Vec<_>>(),
            [node_a.id()]
        );
        let nodes_b = b.scope.list_nodes().expect("nodes");
        assert_eq!(
            nodes_b.iter().map(|n| n.id.clone()).collect::<Vec<_>>(),
            [node_b.id()]
        );
        for (swarm, other) in [(&a, &b), (&b, &a)] {
            let services = swarm.scope.list_services().expect("services");
            assert_eq!(services.len(), 2, "{services:?}");
            let own = format!("hfc/{}/", swarm.scope.swarm_id());
            let foreign = format!("hfc/{}/", other.scope.swarm_id());
            assert!(services.iter().all(|s| s.name.starts_with(&own)));
            assert!(!services.iter().any(|s| s.name.starts_with(&foreign)));
        }
    }
    b.assert_empty();
    drop(b);
    a.assert_empty();
}

/// The same struct as [`RobotState`] but pinned to another (future) layout version.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("hfc.RobotState.v99")]
struct RobotStateOfLayout99 {
    inner: [u8; 80],
    _align: [u64; 0],
}

#[test]
fn a_publisher_of_one_layout_version_cannot_be_subscribed_with_another() {
    let swarm = TestSwarm::new("layout");
    {
        let node = SwarmNode::create(&swarm.scope, "robot-0").expect("node");
        let _states = node
            .publisher::<RobotState>(Service::RobotState)
            .expect("pub");
        let err = node
            .subscriber::<RobotStateOfLayout99>(Service::RobotState)
            .expect_err("another layout must not connect");
        assert!(
            matches!(&err, IpcError::IncompatibleLayout { type_name, .. } if type_name == "hfc.RobotState.v99"),
            "{err}"
        );
        assert!(
            err.to_string().contains("another message layout version"),
            "{err}"
        );
        // A wrong message type on a service is refused the same way.
        let err = node
            .subscriber::<WorldTick>(Service::RobotState)
            .expect_err("wrong type must not connect");
        assert!(matches!(err, IpcError::IncompatibleLayout { .. }), "{err}");
    }
    swarm.assert_empty();
}

#[test]
fn disagreeing_capacities_are_a_clear_error() {
    let swarm = TestSwarm::new("capacity");
    {
        let node = SwarmNode::create(&swarm.scope, "world").expect("node");
        let small = TopicQos {
            max_subscribers: 2,
            ..TopicQos::for_service(Service::WorldTick)
        };
        let _ticks = node
            .publisher_with_qos::<WorldTick>(Service::WorldTick, small)
            .expect("pub");
        let err = node
            .subscriber::<WorldTick>(Service::WorldTick)
            .expect_err("the table asks for more subscribers");
        assert!(matches!(err, IpcError::CapacityMismatch { .. }), "{err}");
    }
    swarm.assert_empty();
}

/// The world tick's service as iceoryx2 has it: its subscriber and listener capacities.
fn tick_service_capacity(node: &SwarmNode) -> (usize, usize) {
    use iceoryx2::prelude::PortFactory as _;
    let name = node
        .scope()
        .iceoryx_service_name(Service::WorldTick)
        .expect("name");
    let pubsub = node
        .inner()
        .service_builder(&name)
        .publish_subscribe::<[RobotSlot]>()
        .user_header::<WorldTick>()
        .open()
        .expect("open the tick's service");
    let events = node
        .inner()
        .service_builder(&name)
        .event()
        .open()
        .expect("open the tick's events");
    (
        pubsub.static_config().max_subscribers(),
        events.static_config().max_listeners(),
    )
}

#[test]
fn a_swarm_sizes_its_services_and_any_process_opens_them() {
    let swarm = TestSwarm::new("sized");
    {
        // A swarm of 4 creates the tick's service for 4 robots, not for MAX_ROBOTS: every
        // send walks every subscriber slot.
        let world = SwarmNode::create(&swarm.scope, "world")
            .expect("node")
            .sized_for(4);
        let ticks = world
            .slice_publisher_sized::<RobotSlot, WorldTick>(Service::WorldTick, 4)
            .expect("pub");
        let want = TopicQos::for_swarm(Service::WorldTick, 4).max_subscribers;
        assert_eq!(want, 2 * 4 + SPARE_PORTS);
        assert_eq!(tick_service_capacity(&world), (want, want));
        // An observer that does not know the size opens it, and so does a robot of it.
        let observer = SwarmNode::create(&swarm.scope, "observer").expect("node");
        let seen = observer
            .slice_subscriber::<RobotSlot, WorldTick>(Service::WorldTick)
            .expect("an observer opens a service sized for 4");
        let robot = SwarmNode::create(&swarm.scope, "robot-0")
            .expect("node")
            .sized_for(4);
        let got = robot
            .slice_subscriber::<RobotSlot, WorldTick>(Service::WorldTick)
            .expect("sub");
        ticks
            .send(&tick(1), &[RobotSlot::default(); 4])
            .expect("send");
        for sub in [&seen, &got] {
            let (t, slots) = sub
                .receive_latest_until(soon(), WaitStrategy::Block)
                .expect("receive")
                .expect("a tick");
            assert_eq!((t.tick, slots.len()), (1, 4));
        }
    }
    {
        // Created by a process that does not know the size: sized for any swarm, and a
        // sized process opens it.
        let observer = SwarmNode::create(&swarm.scope, "observer").expect("node");
        let _sub = observer
            .slice_subscriber::<RobotSlot, WorldTick>(Service::WorldTick)
            .expect("sub");
        let any = TopicQos::for_service(Service::WorldTick).max_subscribers;
        assert_eq!(any, 2 * MAX_ROBOTS + SPARE_PORTS);
        assert_eq!(tick_service_capacity(&observer), (any, any));
        let world = SwarmNode::create(&swarm.scope, "world")
            .expect("node")
            .sized_for(4);
        world
            .slice_publisher_sized::<RobotSlot, WorldTick>(Service::WorldTick, 4)
            .expect("a sized world opens a service sized for any swarm");
    }
    swarm.assert_empty();
}

#[test]
fn bad_swarm_ids_are_refused() {
    for bad in ["", "a/b", "a.b", "ä", &"x".repeat(65)] {
        let err = SwarmScope::new(bad).expect_err("bad id");
        assert!(matches!(err, IpcError::InvalidName(_)), "{bad:?}: {err}");
    }
    let err = SwarmScope::with_root("ok", Path::new("relative/dir")).expect_err("relative");
    assert!(matches!(err, IpcError::InvalidRoot { .. }), "{err}");
}

#[test]
fn the_map_reaches_a_late_joiner_through_history() {
    let swarm = TestSwarm::new("late-map");
    {
        let world = SwarmNode::create(&swarm.scope, "world").expect("node");
        let map = world
            .slice_publisher_sized::<Obstacle, MapInfo>(Service::Map, 2)
            .expect("pub");
        let info = MapInfo {
            width: 20.0,
            height: 10.0,
            obstacle_count: 2,
            ..MapInfo::default()
        };
        let obstacles = [
            Obstacle {
                kind: shm_layout::world_to_robot::OBSTACLE_DISC,
                center: [1.0, 2.0],
                size: [0.5, 0.0],
                ..Obstacle::default()
            },
            Obstacle {
                kind: shm_layout::world_to_robot::OBSTACLE_BOX,
                center: [5.0, 5.0],
                size: [1.0, 2.0],
                ..Obstacle::default()
            },
        ];
        assert_eq!(map.send(&info, &obstacles).expect("send"), 0, "nobody yet");

        let robot = SwarmNode::create(&swarm.scope, "robot-0").expect("node");
        let sub = robot
            .slice_subscriber::<Obstacle, MapInfo>(Service::Map)
            .expect("sub");
        // The world keeps its loop going; history reaches the newcomer on the next update.
        map.update_connections().expect("update");
        let (got_info, got) = sub
            .receive_latest_until(soon(), WaitStrategy::Block)
            .expect("receive")
            .expect("history delivered");
        assert_eq!(got_info, info);
        assert_eq!(got, obstacles);
    }
    swarm.assert_empty();
}

/// More robots than the old fixed tick held (64), in one process: each "robot" here costs this
/// process a few file descriptors, so the full `MAX_ROBOTS` is left to the multi-process runs
/// (`swarm-launch`, whose host check raises the open-file limit).
const MANY_ROBOTS: usize = 128;

#[test]
fn many_robots_fit_the_capacity_table_and_the_tick_carries_their_slots() {
    let swarm = TestSwarm::new("many-robots");
    {
        let world = SwarmNode::create(&swarm.scope, "world").expect("node");
        let ticks = world
            .slice_publisher_sized::<RobotSlot, WorldTick>(Service::WorldTick, MANY_ROBOTS)
            .expect("pub");
        assert!(ticks.fits(MANY_ROBOTS) && !ticks.fits(MANY_ROBOTS + 1));
        let states = world
            .subscriber::<RobotState>(Service::RobotState)
            .expect("sub");
        let robots: Vec<_> = (0..MANY_ROBOTS as u32)
            .map(|id| {
                let node = SwarmNode::create(&swarm.scope, &format!("robot-{id}")).expect("node");
                let sub = node
                    .slice_subscriber::<RobotSlot, WorldTick>(Service::WorldTick)
                    .expect("sub");
                let publ = node
                    .publisher::<RobotState>(Service::RobotState)
                    .expect("pub");
                (id, node, sub, publ)
            })
            .collect();
        let slots: Vec<RobotSlot> = (0..MANY_ROBOTS)
            .map(|i| RobotSlot {
                generation: i as u32,
                ..RobotSlot::default()
            })
            .collect();
        let info = WorldTick {
            robot_count: MANY_ROBOTS as u32,
            ..tick(1)
        };
        assert_eq!(ticks.send(&info, &slots).expect("send"), MANY_ROBOTS);
        for (id, _, sub, publ) in &robots {
            let (t, got) = sub
                .receive_latest_until(soon(), WaitStrategy::Spin)
                .expect("receive")
                .expect("tick");
            assert_eq!(got.len(), MANY_ROBOTS);
            assert_eq!(got[*id as usize].generation, *id);
            publ.send(&RobotState {
                header: Header::new(*id, 0, 0, monotonic_ns()),
                tick: t.tick,
                ..RobotState::default()
            })
            .expect("send");
        }
        let mut answered = std::collections::BTreeSet::new();
        let outcome = states
            .receive_until(soon(), WaitStrategy::default(), |s| {
                answered.insert(s.header.robot_id);
                if answered.len() == MANY_ROBOTS {
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            })
            .expect("receive");
        assert_eq!(outcome, WaitOutcome::Done);
    }
    swarm.assert_empty();
}

const DOOMED_CHILD_ENV: &str = "HFC_IPC_TEST_DOOMED_CHILD";

/// Child half of the dead-node tests: creates a node with a publisher, sends, marks itself
/// ready, then waits (bounded) to be killed. A no-op unless started by [`kill_a_child_with_open_ports`].
#[test]
fn doomed_child() {
    let Ok(spec) = std::env::var(DOOMED_CHILD_ENV) else {
        return;
    };
    let [id, root, ready]: [&str; 3] = spec
        .split('\t')
        .collect::<Vec<_>>()
        .try_into()
        .expect("spec");
    if let Some(name) = id.strip_prefix(FOREIGN) {
        // A foreign iceoryx2 application: its own node name, a service of its own.
        let mut config = iceoryx2::config::Config::default();
        config.global.set_root_path(
            &<iceoryx2::prelude::Path as iceoryx2::prelude::SemanticString<_>>::new(
                format!("{root}/").as_bytes(),
            )
            .expect("root"),
        );
        let node = iceoryx2::prelude::NodeBuilder::new()
            .name(&iceoryx2::prelude::NodeName::new(name).expect("name"))
            .config(&config)
            .create::<iceoryx2::prelude::ipc::Service>()
            .expect("node");
        let service = node
            .service_builder(&"foreign/app/topic".try_into().expect("service name"))
            .publish_subscribe::<u64>()
            .open_or_create()
            .expect("service");
        let publisher = service.publisher_builder().create().expect("pub");
        publisher.send_copy(7).expect("send");
        std::fs::write(ready, b"ready").expect("ready marker");
        std::thread::sleep(Duration::from_secs(30));
        return;
    }
    let scope = SwarmScope::with_root(id, Path::new(root)).expect("scope");
    let node = SwarmNode::create(&scope, "doomed").expect("node");
    let states = node
        .publisher::<RobotState>(Service::RobotState)
        .expect("pub");
    states.send(&RobotState::default()).expect("send");
    std::fs::write(ready, b"ready").expect("ready marker");
    std::thread::sleep(Duration::from_secs(30));
}

/// Swarm-id field of the doomed child's spec that makes it a foreign application's node.
const FOREIGN: &str = "foreign:";

/// Starts the doomed child, waits until it has all its ports, SIGKILLs and reaps it.
/// Returns its pid.
fn kill_a_child_with_open_ports(swarm: &TestSwarm) -> i32 {
    kill_a_child_named(swarm, swarm.scope.swarm_id())
}

/// As [`kill_a_child_with_open_ports`], in `swarm`'s root, with the spec's id field `id`.
fn kill_a_child_named(swarm: &TestSwarm, id: &str) -> i32 {
    let marker_dir = tempfile::tempdir().expect("temp dir");
    let ready = marker_dir.path().join("ready");
    let spec = format!(
        "{}\t{}\t{}",
        id,
        swarm.scope.root_path().display(),
        ready.display()
    );
    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--exact",
            "ipc::tests::doomed_child",
            "--test-threads=1",
            "--quiet",
        ])
        .env(DOOMED_CHILD_ENV, spec)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn child");
    let pid = child.id() as i32;
    let give_up = Instant::now() + Duration::from_secs(20);
    while !ready.exists() {
        if Instant::now() > give_up || child.try_wait().ok().flatten().is_some() {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the child never became ready");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill");
    // Reap at once: an unreaped (zombie) child still counts as alive.
    child.wait().expect("reap");
    pid
}

#[test]
fn a_killed_process_is_listed_dead_and_removed_without_a_node() {
    let swarm = TestSwarm::new("dead-ctl");
    let pid = kill_a_child_with_open_ports(&swarm);
    let nodes = swarm.scope.list_nodes().expect("nodes");
    assert_eq!(nodes.len(), 1, "{nodes:?}");
    assert_eq!(nodes[0].liveness, NodeLiveness::Dead);
    assert_eq!(nodes[0].pid, Some(pid));
    assert_eq!(nodes[0].name, "doomed");
    let report = swarm.scope.remove_dead_nodes().expect("cleanup");
    assert_eq!(
        report,
        CleanupReport {
            cleaned: 1,
            skipped: 0,
            failed: 0
        }
    );
    swarm.assert_empty();
}

#[test]
fn a_new_node_cleans_up_the_dead_nodes_of_its_swarm() {
    let swarm = TestSwarm::new("dead-start");
    kill_a_child_with_open_ports(&swarm);
    {
        let node = SwarmNode::create(&swarm.scope, "restarted").expect("node");
        // iceoryx2 lets one thread per process clean at a time; another test's thread may
        // have been cleaning just then, in which case this node's start-up pass skipped.
        let give_up = Instant::now() + Duration::from_secs(5);
        while swarm.scope.list_nodes().expect("nodes").len() > 1 && Instant::now() < give_up {
            node.cleanup_dead_nodes();
            std::thread::sleep(Duration::from_millis(5));
        }
        let nodes = swarm.scope.list_nodes().expect("nodes");
        assert_eq!(
            nodes
                .iter()
                .map(|n| (n.id.clone(), n.liveness))
                .collect::<Vec<_>>(),
            [(node.id(), NodeLiveness::Alive)]
        );
        // The dead publisher's service went with it; a restarted robot opens it afresh.
        let states = node
            .publisher::<RobotState>(Service::RobotState)
            .expect("pub");
        states.send(&RobotState::default()).expect("send");
    }
    swarm.assert_empty();
}

/// Every iceoryx2 node under `scope`'s root, of any swarm or application: (name, dead).
fn all_nodes(scope: &SwarmScope) -> Vec<(String, bool)> {
    use iceoryx2::node::NodeView as _;
    let mut all = Vec::new();
    iceoryx2::prelude::Node::<iceoryx2::prelude::ipc::Service>::list(scope.config(), |state| {
        let (name, dead) = match &state {
            iceoryx2::node::NodeState::Alive(v) => (v.details().clone(), false),
            iceoryx2::node::NodeState::Dead(v) => (v.details().clone(), true),
            _ => (None, false),
        };
        all.push((
            name.map(|d| d.name().as_str().to_string())
                .unwrap_or_default(),
            dead,
        ));
        iceoryx2::prelude::CallbackProgression::Continue
    })
    .expect("list");
    all.sort();
    all
}

#[test]
fn cleanup_never_touches_another_swarms_or_a_foreign_applications_dead_nodes() {
    let ours = TestSwarm::new("mine");
    let other = ours.beside("other");
    // The foreign application first: with iceoryx2's default config its node creation
    // cleans every dead node it finds, whoever's.
    kill_a_child_named(&ours, &format!("{FOREIGN}foreign-app"));
    kill_a_child_with_open_ports(&other);
    let theirs = [
        (format!("hfc/{}/doomed", other.scope.swarm_id()), true),
        ("foreign-app".to_string(), true),
    ];
    let mut expected = theirs.to_vec();
    expected.sort();
    assert_eq!(all_nodes(&ours.scope), expected);
    assert!(ours.scope.list_nodes().expect("nodes").is_empty());
    // Neither a cleanup of our swarm nor a new node of it touches the two dead nodes.
    assert_eq!(
        ours.scope.remove_dead_nodes().expect("cleanup"),
        CleanupReport::default()
    );
    {
        let node = SwarmNode::create(&ours.scope, "world").expect("node");
        assert_eq!(node.startup_cleanup(), CleanupReport::default());
        let mut with_ours = expected.clone();
        with_ours.push((format!("hfc/{}/world", ours.scope.swarm_id()), false));
        with_ours.sort();
        assert_eq!(all_nodes(&ours.scope), with_ours);
    }
    // The other swarm's cleanup removes its own dead node and leaves the foreign one.
    assert_eq!(other.scope.remove_dead_nodes().expect("cleanup").cleaned, 1);
    assert_eq!(all_nodes(&ours.scope), [("foreign-app".to_string(), true)]);
    other.assert_empty();
    ours.assert_empty();
    // The foreign application's leftovers are its own business; remove them so that the
    // temporary root is empty when it is dropped.
    iceoryx2::prelude::Node::<iceoryx2::prelude::ipc::Service>::list(
        ours.scope.config(),
        |state| {
            if let iceoryx2::node::NodeState::Dead(view) = state {
                let _ = view.try_remove_stale_resources();
            }
            iceoryx2::prelude::CallbackProgression::Continue
        },
    )
    .expect("list");
}

fn valid_swarm_id() -> impl Strategy<Value = String> {
    "[A-Za-z0-9_-]{1,64}"
}

fn any_service() -> impl Strategy<Value = Service> {
    prop_oneof![
        proptest::sample::select(Service::SWARM_WIDE.to_vec()),
        (0..MAX_ROBOTS as u32).prop_map(|robot_id| Service::PolicyWeights { robot_id }),
    ]
}

proptest! {
    #[test]
    fn service_names_of_two_swarm_ids_never_collide(
        a in valid_swarm_id(),
        b in valid_swarm_id(),
        sa in any_service(),
        sb in any_service(),
    ) {
        prop_assume!(a != b);
        prop_assert_ne!(service_name(&a, sa).unwrap(), service_name(&b, sb).unwrap());
    }

    #[test]
    fn no_node_name_prefix_is_a_prefix_of_another(a in valid_swarm_id(), b in valid_swarm_id()) {
        prop_assume!(a != b);
        let (pa, pb) = (node_name_prefix(&a).unwrap(), node_name_prefix(&b).unwrap());
        prop_assert!(!pa.starts_with(&pb) && !pb.starts_with(&pa));
    }

    #[test]
    fn swarm_ids_outside_the_alphabet_are_refused(id in ".{0,80}") {
        let valid = !id.is_empty()
            && id.len() <= 64
            && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        prop_assert_eq!(SwarmScope::new(&id).is_ok(), valid);
    }
}
