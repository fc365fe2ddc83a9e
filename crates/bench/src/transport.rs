//! The transports a benchmark compares, and the socket plumbing of the two baselines.
//!
//! iceoryx2 runs through the swarm's own [`hfc_runtime::ipc`] ports (the `iceoryx2` variant with the
//! swarm's default [`WaitStrategy`], `iceoryx2-poll` with [`WaitStrategy::Spin`]). The
//! baselines are what a user would write instead: one blocking `SOCK_STREAM` connection per
//! robot, Unix domain or TCP over loopback with `TCP_NODELAY` on both ends.

use super::BenchError;
use hfc_runtime::ipc::WaitStrategy;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A transport under test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Transport {
    /// iceoryx2 with the swarm's wait strategy ([`WaitStrategy::default`]).
    #[serde(rename = "iceoryx2")]
    Iceoryx2,
    /// iceoryx2 polling the subscriber in a yield loop ([`WaitStrategy::Spin`]).
    #[serde(rename = "iceoryx2-poll")]
    Iceoryx2Poll,
    /// Unix domain stream sockets, blocking reads.
    #[serde(rename = "uds")]
    Uds,
    /// TCP over 127.0.0.1 with `TCP_NODELAY`, blocking reads.
    #[serde(rename = "tcp")]
    Tcp,
}

impl Transport {
    /// Every transport, in report order.
    pub const ALL: [Transport; 4] = [
        Transport::Iceoryx2,
        Transport::Iceoryx2Poll,
        Transport::Uds,
        Transport::Tcp,
    ];

    /// The name used in JSON and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Iceoryx2Poll => "iceoryx2-poll",
            Transport::Uds => "uds",
            Transport::Tcp => "tcp",
        }
    }

    /// The iceoryx2 wait strategy, for the iceoryx2 transports.
    pub fn wait_strategy(self) -> Option<WaitStrategy> {
        match self {
            Transport::Iceoryx2 => Some(WaitStrategy::default()),
            Transport::Iceoryx2Poll => Some(WaitStrategy::Spin),
            Transport::Uds | Transport::Tcp => None,
        }
    }

    /// How the receivers wait, for people: `spin-then-block:50`, `spin`, `blocking read`.
    pub fn wait_description(self) -> String {
        self.wait_strategy()
            .map_or_else(|| "blocking read".to_string(), |w| w.to_string())
    }
}

impl std::fmt::Display for Transport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Transport {
    type Err = BenchError;

    fn from_str(s: &str) -> Result<Self, BenchError> {
        Transport::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                BenchError::BadInput(format!(
                    "unknown transport {s:?} (iceoryx2, iceoryx2-poll, uds, tcp)"
                ))
            })
    }
}

/// A connected byte stream of either baseline.
pub(crate) trait Stream: Read + Write + Send {
    /// Bounds every later read: a silent peer ends the wait with an error.
    fn set_timeout(&self, timeout: Duration) -> std::io::Result<()>;
}
impl Stream for UnixStream {
    fn set_timeout(&self, timeout: Duration) -> std::io::Result<()> {
        self.set_read_timeout(Some(timeout))
    }
}
impl Stream for TcpStream {
    fn set_timeout(&self, timeout: Duration) -> std::io::Result<()> {
        self.set_read_timeout(Some(timeout))
    }
}

/// The listening end of a baseline, bound before the children start.
pub(crate) enum SocketServer {
    Uds {
        listener: UnixListener,
        dir: PathBuf,
        path: PathBuf,
    },
    Tcp {
        listener: TcpListener,
    },
}

impl SocketServer {
    /// Binds a fresh Unix socket in a private temp directory, or TCP on 127.0.0.1, port 0.
    pub(crate) fn bind(transport: Transport, tag: &str) -> Result<SocketServer, BenchError> {
        match transport {
            Transport::Uds => {
                let dir = std::env::temp_dir().join(format!("hfc-{tag}-{}", std::process::id()));
                std::fs::create_dir_all(&dir)
                    .map_err(BenchError::io(format!("create {}", dir.display())))?;
                let path = dir.join("bench.sock");
                let _ = std::fs::remove_file(&path);
                let listener = UnixListener::bind(&path)
                    .map_err(BenchError::io(format!("bind {}", path.display())))?;
                Ok(SocketServer::Uds {
                    listener,
                    dir,
                    path,
                })
            }
            Transport::Tcp => {
                let listener = TcpListener::bind("127.0.0.1:0")
                    .map_err(BenchError::io("bind TCP 127.0.0.1:0"))?;
                Ok(SocketServer::Tcp { listener })
            }
            other => Err(BenchError::BadInput(format!("{other} is not a socket"))),
        }
    }

    /// The address a child connects to (a path or `127.0.0.1:port`).
    pub(crate) fn address(&self) -> Result<String, BenchError> {
        match self {
            SocketServer::Uds { path, .. } => Ok(path.display().to_string()),
            SocketServer::Tcp { listener } => listener
                .local_addr()
                .map(|a| a.to_string())
                .map_err(BenchError::io("TCP local address")),
        }
    }

    /// Accepts `n` connections before `deadline`; `alive` is asked between attempts and
    /// ends the wait with its error (a child that exited cannot connect any more).
    pub(crate) fn accept(
        &self,
        n: usize,
        deadline: Instant,
        mut alive: impl FnMut() -> Result<(), BenchError>,
    ) -> Result<Vec<Box<dyn Stream>>, BenchError> {
        let set_nb = |nb: bool| match self {
            SocketServer::Uds { listener, .. } => listener.set_nonblocking(nb),
            SocketServer::Tcp { listener } => listener.set_nonblocking(nb),
        };
        set_nb(true).map_err(BenchError::io("listener non-blocking"))?;
        let mut out: Vec<Box<dyn Stream>> = Vec::with_capacity(n);
        while out.len() < n {
            let accepted: std::io::Result<Box<dyn Stream>> = match self {
                SocketServer::Uds { listener, .. } => listener.accept().and_then(|(s, _)| {
                    s.set_nonblocking(false)?;
                    Ok(Box::new(s) as Box<dyn Stream>)
                }),
                SocketServer::Tcp { listener } => listener.accept().and_then(|(s, _)| {
                    s.set_nonblocking(false)?;
                    s.set_nodelay(true)?;
                    Ok(Box::new(s) as Box<dyn Stream>)
                }),
            };
            match accepted {
                Ok(s) => out.push(s),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    alive()?;
                    if Instant::now() >= deadline {
                        return Err(BenchError::Child(format!(
                            "only {} of {n} children connected in time",
                            out.len()
                        )));
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => return Err(BenchError::io("accept")(e)),
            }
        }
        Ok(out)
    }
}

impl Drop for SocketServer {
    fn drop(&mut self) {
        if let SocketServer::Uds { dir, path, .. } = self {
            let _ = std::fs::remove_file(&*path);
            let _ = std::fs::remove_dir(&*dir);
        }
    }
}

/// Connects a child to the baseline server at `address`; reads time out after `read_timeout`
/// (a silent parent ends the child instead of hanging it).
pub(crate) fn connect(
    transport: Transport,
    address: &str,
    read_timeout: Duration,
) -> Result<Box<dyn Stream>, BenchError> {
    let what = || format!("connect to {address}");
    match transport {
        Transport::Uds => {
            let s = UnixStream::connect(address).map_err(BenchError::io(what()))?;
            s.set_read_timeout(Some(read_timeout))
                .map_err(BenchError::io(what()))?;
            Ok(Box::new(s))
        }
        Transport::Tcp => {
            let s = TcpStream::connect(address).map_err(BenchError::io(what()))?;
            s.set_nodelay(true).map_err(BenchError::io(what()))?;
            s.set_read_timeout(Some(read_timeout))
                .map_err(BenchError::io(what()))?;
            Ok(Box::new(s))
        }
        other => Err(BenchError::BadInput(format!("{other} is not a socket"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transport_names_round_trip_and_match_serde() {
        for t in Transport::ALL {
            assert_eq!(t.name().parse::<Transport>().ok(), Some(t));
            assert_eq!(
                serde_json::to_string(&t).ok(),
                Some(format!("\"{}\"", t.name()))
            );
        }
        assert!("udp".parse::<Transport>().is_err());
    }
}
