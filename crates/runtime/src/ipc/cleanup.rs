//! The clean-up of what dead nodes (a `kill -9`) left behind.

use iceoryx2::prelude::*;

/// Removes what dead nodes (a `kill -9`) left in `/dev/shm` and `/tmp/iceoryx2`.
/// Returns how many dead nodes were cleaned.
pub fn clean_dead_nodes() -> usize {
    // One clean-up at a time in a process: a curriculum's arms start their runs at
    // once, and two clean-ups of one dead node race each other's removals.
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    set_log_level_from_env_or(LogLevel::Error);
    let config = Config::global_config();
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(node) = state {
            dead.push(node);
        }
        CallbackProgression::Continue
    });
    use iceoryx2::node::NodeView as _;
    dead.into_iter()
        .filter(|node| {
            let id = *node.id();
            match node.clone().try_remove_stale_resources() {
                Ok(()) => true,
                Err(iceoryx2::node::NodeCleanupFailure::InternalError) => {
                    remove_stale_tags(config, id) && retry_cleanup(config, id)
                }
                Err(_) => false,
            }
        })
        .count()
}

/// iceoryx2 (0.10) keeps a dead node's tag of a service or port that was gone
/// before the clean-up, and then cannot remove the node's folder, so the node stays
/// for ever. After a clean-up that got that far, the folder holds only such tags:
/// they name nothing, and are removed. Returns whether there were only tags.
fn remove_stale_tags(config: &Config, id: iceoryx2::identifiers::UniqueNodeId) -> bool {
    let dir = std::path::Path::new(&config.global.root_path().to_string())
        .join(config.global.node.directory.to_string())
        .join(id.value().to_string());
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return false;
    };
    let files: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    let is_tag = |p: &std::path::PathBuf| {
        p.extension()
            .is_some_and(|x| x == "service_tag" || x == "port_tag")
    };
    if files.is_empty() || !files.iter().all(is_tag) {
        return false;
    }
    files.iter().all(|f| std::fs::remove_file(f).is_ok())
}

/// The clean-up of node `id` again, if it is still dead.
fn retry_cleanup(config: &Config, id: iceoryx2::identifiers::UniqueNodeId) -> bool {
    match Node::<ipc::Service>::state_of(config, id) {
        Ok(Some(NodeState::Dead(node))) => node.try_remove_stale_resources().is_ok(),
        _ => false,
    }
}
