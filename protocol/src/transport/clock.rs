//! Clocks every process reads the same, so a time stamped in one process
//! can be subtracted in another (latency): `CLOCK_MONOTONIC` within one
//! machine, `CLOCK_REALTIME` across machines.

/// Nanoseconds of `CLOCK_MONOTONIC` (system-wide, not per process).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC exists on
    // every Linux and cannot fail with a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0);
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Nanoseconds of `CLOCK_REALTIME` since the Unix epoch: the clock two
/// machines share as well as their time synchronisation does (NTP: about a
/// millisecond), where `CLOCK_MONOTONIC` counts from each machine's boot.
/// For latencies between hosts; it can step when the clock is set, so never
/// for timeouts.
pub fn realtime_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_REALTIME exists on
    // every Linux and cannot fail with a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
    debug_assert_eq!(rc, 0);
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}
