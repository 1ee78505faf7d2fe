//! What one actor process's JSON log says about its run, read by a binary
//! so that scripts never match log text (`actor process-log`, used by
//! `deploy/chaos.sh`). The actor marks the events scripts need with an
//! `event` field whose values are the constants here; a process killed
//! with `kill -9` writes no report, but its log has what it did.

use serde::Serialize;

/// `event` of the log line written when the first weights arrived; its
/// `after_start_ms` field is how long after the process's start.
pub const FIRST_WEIGHTS: &str = "first_weights";
/// `event` of the log line written when weights of a restarted learner
/// arrived (a version at or below the one held).
pub const RESTARTED_LEARNER: &str = "restarted_learner";

/// What a process's log says.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ProcessLog {
    /// Lines that are JSON objects (the rest is skipped: a line cut by a
    /// `kill -9`, or another writer's text).
    pub json_lines: u64,
    /// Milliseconds from the process's start to its first weights, if they came.
    pub first_weights_after_ms: Option<f64>,
    /// Whether weights of a restarted learner arrived.
    pub restarted_learner_seen: bool,
}

/// Reads the JSON log lines of one actor process (`--log-format json`).
pub fn read(text: &str) -> ProcessLog {
    let mut log = ProcessLog::default();
    for line in text.lines() {
        let Ok(serde_json::Value::Object(v)) = serde_json::from_str::<serde_json::Value>(line) else { continue };
        log.json_lines += 1;
        match v.get("event").and_then(|e| e.as_str()) {
            Some(FIRST_WEIGHTS) if log.first_weights_after_ms.is_none() => {
                log.first_weights_after_ms = v.get("after_start_ms").and_then(serde_json::Value::as_f64);
            }
            Some(RESTARTED_LEARNER) => log.restarted_learner_seen = true,
            _ => {}
        }
    }
    log
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_are_found_by_their_field_and_cut_lines_are_skipped() {
        let text = concat!(
            "{\"level\":\"INFO\",\"event\":\"first_weights\",\"after_start_ms\":12.5,\"message\":\"any words\"}\n",
            "{\"level\":\"INFO\",\"event\":\"first_weights\",\"after_start_ms\":99.0}\n",
            "not json\n",
            "{\"level\":\"INFO\",\"message\":\"a restarted learner's weights arrived\"}\n",
            "{\"level\":\"INFO\",\"event\":\"restar",
        );
        let log = read(text);
        assert_eq!(log.json_lines, 3);
        assert_eq!(log.first_weights_after_ms, Some(12.5), "the first one");
        assert!(!log.restarted_learner_seen, "a message alone is not the event");
        let log = read("{\"event\":\"restarted_learner\"}\n");
        assert!(log.restarted_learner_seen);
        assert_eq!(log.first_weights_after_ms, None);
    }
}
