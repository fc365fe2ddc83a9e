//! The one place where service names are built.
//!
//! Every service of a swarm is named `hfc/<swarm-id>/v<LAYOUT_VERSION>/<service>`:
//! - the swarm id keeps two swarms on one machine apart (it also selects their iceoryx2
//!   prefix, see `hfc_swarm::ipc`), and is restricted to `[A-Za-z0-9_-]{1,64}`, so it can never
//!   contain the `/` that ends it and two different ids never give the same name;
//! - the layout version keeps binaries built with different layouts from ever opening the
//!   same service;
//! - per-robot services end in the robot id.
//!
//! A topic's paired event service (the "new sample" wake-up) has the same name: iceoryx2 keys
//! a service by name *and* messaging pattern.

use core::fmt;

use crate::{LAYOUT_VERSION, MAX_ROBOTS};

/// Longest accepted swarm id, in bytes.
pub const MAX_SWARM_ID_LEN: usize = 64;

/// The services of a swarm, with the payload each carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Service {
    /// world → robots, trainer, recorder: [`WorldTick`](crate::WorldTick), once per tick.
    WorldTick,
    /// robots → world and peers: [`RobotState`](crate::RobotState), all robots on one service.
    RobotState,
    /// world → everyone: `[Obstacle]` slice with a [`MapInfo`](crate::MapInfo) user header,
    /// published once, kept in history for late joiners.
    Map,
    /// world → trainer and recorder only: [`TargetState`](crate::TargetState).
    TargetState,
    /// world → the `greedy-oracle` reference strategy only: [`OracleTarget`](crate::OracleTarget).
    OracleTarget,
    /// robots → trainer: [`Transition`](crate::Transition).
    Transition,
    /// trainer → one robot: `[f32]` weights with a [`PolicyWeights`](crate::PolicyWeights) user
    /// header.
    PolicyWeights {
        /// The robot the weights are for, `< MAX_ROBOTS`.
        robot_id: u32,
    },
    /// `swarm-ctl` → launcher: [`ControlRequest`](crate::ControlRequest).
    ControlRequest,
    /// launcher → `swarm-ctl`: [`ControlReply`](crate::ControlReply).
    ControlReply,
    /// world → observers: [`WorldHealth`](crate::WorldHealth), newest kept in history.
    WorldHealth,
    /// every process → observers: [`Refusals`](crate::Refusals), each publisher's newest
    /// kept in history.
    Refusals,
}

impl Service {
    /// Every service that exists once per swarm (all but the per-robot ones).
    pub const SWARM_WIDE: [Service; 10] = [
        Service::WorldTick,
        Service::RobotState,
        Service::Map,
        Service::TargetState,
        Service::OracleTarget,
        Service::Transition,
        Service::ControlRequest,
        Service::ControlReply,
        Service::WorldHealth,
        Service::Refusals,
    ];
}

/// Why a service name could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ServiceNameError {
    /// The swarm id is the empty string.
    EmptySwarmId,
    /// The swarm id is longer than [`MAX_SWARM_ID_LEN`] bytes.
    SwarmIdTooLong {
        /// Its length in bytes.
        len: usize,
    },
    /// The swarm id contains a character outside `[A-Za-z0-9_-]`.
    InvalidSwarmIdChar {
        /// The offending character.
        ch: char,
        /// Its byte index in the id.
        index: usize,
    },
    /// A per-robot service was asked for a robot id `>= MAX_ROBOTS`.
    RobotIdOutOfRange {
        /// The robot id asked for.
        robot_id: u32,
    },
}

impl fmt::Display for ServiceNameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EmptySwarmId => write!(f, "the swarm id is empty"),
            Self::SwarmIdTooLong { len } => write!(
                f,
                "the swarm id is {len} bytes long, at most {MAX_SWARM_ID_LEN} are allowed"
            ),
            Self::InvalidSwarmIdChar { ch, index } => write!(
                f,
                "the swarm id has {ch:?} at byte {index}; only A-Z, a-z, 0-9, '_' and '-' are allowed"
            ),
            Self::RobotIdOutOfRange { robot_id } => write!(
                f,
                "robot id {robot_id} is out of range; robot ids are 0..{MAX_ROBOTS}"
            ),
        }
    }
}

impl std::error::Error for ServiceNameError {}

/// Checks that `swarm_id` matches `[A-Za-z0-9_-]{1,64}`.
pub fn validate_swarm_id(swarm_id: &str) -> Result<(), ServiceNameError> {
    if swarm_id.is_empty() {
        return Err(ServiceNameError::EmptySwarmId);
    }
    if swarm_id.len() > MAX_SWARM_ID_LEN {
        return Err(ServiceNameError::SwarmIdTooLong {
            len: swarm_id.len(),
        });
    }
    match swarm_id
        .char_indices()
        .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
    {
        Some((index, ch)) => Err(ServiceNameError::InvalidSwarmIdChar { ch, index }),
        None => Ok(()),
    }
}

/// The iceoryx2 service name of `service` in swarm `swarm_id`:
/// `hfc/<swarm-id>/v<LAYOUT_VERSION>/<service>`.
pub fn service_name(swarm_id: &str, service: Service) -> Result<String, ServiceNameError> {
    validate_swarm_id(swarm_id)?;
    let tail = match service {
        Service::WorldTick => "world/tick".to_string(),
        Service::RobotState => "robot/state".to_string(),
        Service::Map => "world/map".to_string(),
        Service::TargetState => "world/target".to_string(),
        Service::OracleTarget => "world/oracle-target".to_string(),
        Service::Transition => "robot/transition".to_string(),
        Service::PolicyWeights { robot_id } => {
            if robot_id as usize >= MAX_ROBOTS {
                return Err(ServiceNameError::RobotIdOutOfRange { robot_id });
            }
            format!("trainer/weights/robot-{robot_id}")
        }
        Service::ControlRequest => "control/request".to_string(),
        Service::ControlReply => "control/reply".to_string(),
        Service::WorldHealth => "world/health".to_string(),
        Service::Refusals => "refusals".to_string(),
    };
    Ok(format!("hfc/{swarm_id}/v{LAYOUT_VERSION}/{tail}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    fn all_services() -> Vec<Service> {
        let mut all = Service::SWARM_WIDE.to_vec();
        all.extend((0..MAX_ROBOTS as u32).map(|robot_id| Service::PolicyWeights { robot_id }));
        all
    }

    #[test]
    fn names_have_the_documented_shape() {
        assert_eq!(
            service_name("alpha", Service::WorldTick).as_deref(),
            Ok(format!("hfc/alpha/v{LAYOUT_VERSION}/world/tick").as_str())
        );
        assert_eq!(
            service_name("alpha", Service::PolicyWeights { robot_id: 7 }).as_deref(),
            Ok(format!("hfc/alpha/v{LAYOUT_VERSION}/trainer/weights/robot-7").as_str())
        );
    }

    #[test]
    fn services_of_one_swarm_have_distinct_names() {
        let names: BTreeSet<String> = all_services()
            .into_iter()
            .map(|s| service_name("s", s).expect("valid id"))
            .collect();
        assert_eq!(names.len(), all_services().len());
    }

    #[test]
    fn services_of_two_swarm_ids_never_collide() {
        // Ids that are prefixes of each other, differ only in case or in '_' vs '-', and
        // ids of maximal length: the cases where naive concatenation could collide.
        let long_a = "a".repeat(MAX_SWARM_ID_LEN);
        let long_b = format!("{}b", "a".repeat(MAX_SWARM_ID_LEN - 1));
        let ids = [
            "a", "A", "ab", "a-b", "a_b", "a-", "a_", "-a", "_a", "v1", "hfc", "world", "0", "00",
            &long_a, &long_b,
        ];
        let mut seen = BTreeSet::new();
        for id in ids {
            for service in all_services() {
                let name = service_name(id, service).expect("valid id");
                assert!(seen.insert(name.clone()), "{name} built twice");
            }
        }
    }

    #[test]
    fn bad_swarm_ids_are_refused() {
        assert_eq!(
            service_name("", Service::WorldTick),
            Err(ServiceNameError::EmptySwarmId)
        );
        assert_eq!(
            service_name(&"x".repeat(MAX_SWARM_ID_LEN + 1), Service::WorldTick),
            Err(ServiceNameError::SwarmIdTooLong {
                len: MAX_SWARM_ID_LEN + 1
            })
        );
        for (id, ch, index) in [
            ("a/b", '/', 1),
            ("a b", ' ', 1),
            ("a.b", '.', 1),
            ("ä", 'ä', 0),
            ("x\0", '\0', 1),
        ] {
            assert_eq!(
                service_name(id, Service::RobotState),
                Err(ServiceNameError::InvalidSwarmIdChar { ch, index }),
                "{id:?}"
            );
        }
        assert!(validate_swarm_id(&"x".repeat(MAX_SWARM_ID_LEN)).is_ok());
    }

    #[test]
    fn per_robot_service_refuses_out_of_range_robot_ids() {
        assert_eq!(
            service_name(
                "s",
                Service::PolicyWeights {
                    robot_id: MAX_ROBOTS as u32
                }
            ),
            Err(ServiceNameError::RobotIdOutOfRange {
                robot_id: MAX_ROBOTS as u32
            })
        );
    }

    #[test]
    fn error_messages_name_the_problem() {
        let e = service_name("a.b", Service::Map).expect_err("bad id");
        assert!(e.to_string().contains("'.'"), "{e}");
    }
}
