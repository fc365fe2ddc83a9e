//! A swarm of one test, for the transport's own tests and those of crates built on it (as
//! iceoryx2's `testing` module): a unique swarm id and a private iceoryx2 root directory, and
//! a check that nothing of the swarm is left afterwards. Its checks panic: it is for tests.
//!
//! Several swarms of one test can share a root directory ([`TestSwarm::beside`]): that is
//! how swarms live on a real machine (all under iceoryx2's default root), apart only by name.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::SwarmScope;

/// A swarm of one test: unique id, private root directory (removed when the last swarm
/// sharing it is dropped).
pub struct TestSwarm {
    pub scope: SwarmScope,
    root: Arc<tempfile::TempDir>,
}

impl TestSwarm {
    pub fn new(test: &str) -> Self {
        let root = Arc::new(tempfile::tempdir().expect("temp dir"));
        Self::in_root(test, root)
    }

    /// Another swarm in the same iceoryx2 root directory as `self`.
    pub fn beside(&self, test: &str) -> Self {
        Self::in_root(test, Arc::clone(&self.root))
    }

    fn in_root(test: &str, root: Arc<tempfile::TempDir>) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut id = format!("t{}-{n}-{test}", std::process::id());
        id.truncate(shm_layout::services::MAX_SWARM_ID_LEN);
        let scope = SwarmScope::with_root(&id, root.path()).expect("scope");
        Self { scope, root }
    }

    /// Nothing of the swarm is left: no node and no service of it (alive or dead) in
    /// iceoryx2's listings, and — when the swarm has the root directory to itself — no file
    /// at all under the root's node and service directories.
    pub fn assert_empty(&self) {
        let nodes = self.scope.list_nodes().expect("list nodes");
        assert!(nodes.is_empty(), "nodes left: {nodes:?}");
        let services = self.scope.list_services().expect("list services");
        assert!(services.is_empty(), "services left: {services:?}");
        if Arc::strong_count(&self.root) == 1 {
            let files = files_under(&self.scope.root_path());
            assert!(files.is_empty(), "files left: {files:?}");
        }
    }
}

/// Files (recursively) under `dir`. Read-only.
fn files_under(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return found;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            found.extend(files_under(&path));
        } else {
            found.push(path.display().to_string());
        }
    }
    found
}
