//! Stream continuity: whether a batch carries on the last batch used from
//! the same actor (the same publisher port, the next sequence number), so
//! that the reward scaler's running return and GAE's bootstrap see one
//! unbroken episode stream per actor ([`Fragment::continues_previous`](crate::rollout::Fragment)).
//! A dropped (stale) batch, a restarted actor (a new port) or a lost batch
//! (a gap in the sequence) breaks it.

use std::collections::HashMap;

use crate::rollout::BatchId;

/// Per actor: the port and sequence number of the batch that would carry on
/// the last one used.
#[derive(Debug, Default)]
pub(super) struct Streams {
    next: HashMap<u32, (String, u64)>,
}

impl Streams {
    /// Records batch `id` as used; true if it carries on the actor's last used batch.
    pub(super) fn use_batch(&mut self, id: &BatchId) -> bool {
        let carries_on = self.next.get(&id.actor_id).is_some_and(|(port, seq)| *port == id.port && *seq == id.sequence);
        self.next.insert(id.actor_id, (id.port.clone(), id.sequence + 1));
        carries_on
    }

    /// The actor's batch was dropped: its next batch does not carry on the last one used.
    pub(super) fn break_stream(&mut self, actor_id: u32) {
        self.next.remove(&actor_id);
    }
}
