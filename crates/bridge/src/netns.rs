//! Separate hosts on one machine, for the bridge's tests and benchmark: two network namespaces
//! joined by a veth pair (addresses [`Hosts::ADDR_A`] and [`Hosts::ADDR_B`], which exist on
//! that pair only, so no traffic leaves the namespaces made here), and a way to start a
//! program on one of them with its own mount namespace and private tmpfs `/dev/shm` and
//! `/tmp`, so processes of different hosts cannot share memory and everything between them
//! crosses the bridge.
//!
//! Invariants: [`Hosts`] removes both namespaces (and with them the veth pair) when dropped,
//! also after a failed set-up; making them needs root and iproute2 / util-linux, and the
//! error says which is missing.

use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Why the hosts could not be made.
#[derive(Debug, thiserror::Error)]
pub enum NetnsError {
    /// Network namespaces need CAP_SYS_ADMIN.
    #[error("not root: network namespaces need CAP_SYS_ADMIN")]
    NotRoot,
    /// A tool is not installed.
    #[error("{0} is not installed (iproute2 / util-linux)")]
    MissingTool(&'static str),
    /// An `ip` command failed.
    #[error("ip {args}: {reason}")]
    Ip { args: String, reason: String },
}

/// Two namespaces, "hosts" `a` and `b`, joined by a veth pair; removed on drop.
#[derive(Debug)]
pub struct Hosts {
    /// Host a's network namespace.
    pub a: String,
    /// Host b's network namespace.
    pub b: String,
    veth_a: String,
}

impl Hosts {
    /// Host a's address on the veth pair.
    pub const ADDR_A: &'static str = "10.231.0.1";
    /// Host b's address on the veth pair.
    pub const ADDR_B: &'static str = "10.231.0.2";

    /// Make the namespaces; `tag` (a few letters) keeps the names of concurrent users apart.
    pub fn make(tag: &str) -> Result<Hosts, NetnsError> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err(NetnsError::NotRoot);
        }
        for tool in ["ip", "unshare", "nsenter"] {
            // A spawn failure means the tool is missing; its exit status does not matter.
            let spawned = Command::new(tool)
                .arg("-h")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
            if spawned.is_err() {
                return Err(NetnsError::MissingTool(tool));
            }
        }
        let n = std::process::id() % 100_000;
        let hosts = Hosts {
            a: format!("hfcA{n}{tag}"),
            b: format!("hfcB{n}{tag}"),
            veth_a: format!("va{n}{tag}"),
        };
        let veth_b = format!("vb{n}{tag}");
        // From here on the drop removes whatever was made, also on an early return.
        ip(&["netns", "add", &hosts.a])?;
        ip(&["netns", "add", &hosts.b])?;
        ip(&[
            "link",
            "add",
            &hosts.veth_a,
            "netns",
            &hosts.a,
            "type",
            "veth",
            "peer",
            "name",
            &veth_b,
            "netns",
            &hosts.b,
        ])?;
        let a_cidr = format!("{}/30", Self::ADDR_A);
        let b_cidr = format!("{}/30", Self::ADDR_B);
        ip(&["-n", &hosts.a, "addr", "add", &a_cidr, "dev", &hosts.veth_a])?;
        ip(&["-n", &hosts.b, "addr", "add", &b_cidr, "dev", &veth_b])?;
        for (ns, dev) in [(&hosts.a, &hosts.veth_a), (&hosts.b, &veth_b)] {
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
            ip(&["-n", ns, "link", "set", dev, "up"])?;
        }
        Ok(hosts)
    }

    /// Bring host a's end of the link down or up.
    pub fn link(&self, up: bool) -> Result<(), NetnsError> {
        let state = if up { "up" } else { "down" };
        ip(&["-n", &self.a, "link", "set", &self.veth_a, state])
    }

    /// `program args…` on host `ns` (one of [`Hosts::a`], [`Hosts::b`]) in a fresh mount
    /// namespace with private `/dev/shm` and `/tmp`; the directories in `keep` that lie under
    /// `/tmp` (the binaries, the caller's files) stay visible there. The caller sets stdio
    /// and spawns.
    pub fn command(ns: &str, keep: &[PathBuf], program: &str, args: &[String]) -> Command {
        let mut cmd = Command::new("ip");
        cmd.args([
            "netns",
            "exec",
            ns,
            "unshare",
            "--mount",
            "--propagation",
            "private",
        ])
        .args(["sh", "-c", HOST_SCRIPT, "sh"])
        // Space-separated (the paths of a build have no spaces).
        .arg(
            keep.iter()
                .map(|p| p.to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join(" "),
        )
        .arg(program)
        .args(args);
        cmd
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in [&self.a, &self.b] {
            let _ = Command::new("ip")
                .args(["netns", "del", ns])
                .stderr(Stdio::null())
                .status();
        }
    }
}

fn ip(args: &[&str]) -> Result<(), NetnsError> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|_| NetnsError::MissingTool("ip"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(NetnsError::Ip {
            args: args.join(" "),
            reason: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        })
    }
}

/// Mount a private /dev/shm and /tmp, bring back the kept directories that were under /tmp,
/// then exec the program.
const HOST_SCRIPT: &str = r#"set -e
keep="$1"; shift
mount -t tmpfs -o size=512m hfc-shm /dev/shm
i=0
for d in $keep; do
  case "$d" in /tmp/*) mkdir -p "/dev/shm/.keep$i" && mount --bind "$d" "/dev/shm/.keep$i" ;; esac
  i=$((i+1))
done
mount -t tmpfs hfc-tmp /tmp
i=0
for d in $keep; do
  case "$d" in /tmp/*)
    mkdir -p "$d" && mount --move "/dev/shm/.keep$i" "$d" && rmdir "/dev/shm/.keep$i" ;;
  esac
  i=$((i+1))
done
exec "$@"
"#;
