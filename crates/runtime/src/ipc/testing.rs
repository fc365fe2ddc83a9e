//! A swarm of one test, for the transport's own tests and those of crates built on it (as
//! iceoryx2's `testing` module): a unique swarm id and a private iceoryx2 root directory, and
//! a check that nothing of the swarm is left afterwards. Its checks panic: it is for tests.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::SwarmScope;

/// A swarm of one test: unique id, private root directory (removed on drop).
pub struct TestSwarm {
    pub scope: SwarmScope,
    _root: tempfile::TempDir,
}

impl TestSwarm {
    pub fn new(test: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut id = format!("t{}-{n}-{test}", std::process::id());
        id.truncate(shm_layout::services::MAX_SWARM_ID_LEN);
        let root = tempfile::tempdir().expect("temp dir");
        let scope = SwarmScope::with_root(&id, root.path()).expect("scope");
        Self { scope, _root: root }
    }

    /// Nothing of the swarm is left: no node, no service, no file with its prefix in
    /// `/dev/shm` or under its root directory.
    pub fn assert_empty(&self) {
        let nodes = self.scope.list_nodes().expect("list nodes");
        assert!(nodes.is_empty(), "nodes left: {nodes:?}");
        let services = self.scope.list_services().expect("list services");
        assert!(services.is_empty(), "services left: {services:?}");
        self.scope.release_namespace().expect("release namespace");
        let files = files_with_prefix(Path::new("/dev/shm"), self.scope.prefix())
            .into_iter()
            .chain(files_with_prefix(
                &self.scope.root_path(),
                self.scope.prefix(),
            ))
            .collect::<Vec<_>>();
        assert!(files.is_empty(), "files left: {files:?}");
    }
}

/// Files (recursively) under `dir` whose name starts with `prefix`. Read-only.
fn files_with_prefix(dir: &Path, prefix: &str) -> Vec<String> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return found;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            found.extend(files_with_prefix(&path, prefix));
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path.display().to_string());
        }
    }
    found
}
