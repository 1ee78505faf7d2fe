//! Process-wide settings every grasp binary applies first.

/// Makes every file and folder this process creates from now on readable
/// and writable by its owner only (umask 077): checkpoints, metrics, logs,
/// and iceoryx2's shared memory and service files in `/dev/shm` and
/// `/tmp/iceoryx2`. Returns the previous mask.
pub fn restrict_new_files_to_owner() -> u32 {
    // SAFETY: umask only swaps the process's file-creation mask; it cannot fail.
    unsafe { libc::umask(0o077) }
}
