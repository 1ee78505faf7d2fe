//! Which episode an environment runs next: the seed sets of
//! `grasp_protocol::seeds`, walked as `actor eval` walks them.

use grasp_protocol::seeds::{SeedPurpose, SeedSet};

/// One environment's walk through a seed set: its `k`-th episode since the
/// last seeded reset is episode `offset + k × stride` of the set. A single
/// environment has offset 0 and stride 1 (episodes 0, 1, 2, … as `actor
/// eval --seed S` runs them); sub-environment `i` of `n` has offset `i` and
/// stride `n`, so that together they run exactly those episodes.
#[derive(Debug, Clone)]
pub struct EpisodeSeeds {
    offset: u64,
    stride: u64,
    set: SeedSet,
    /// Episodes started since the last seeded reset.
    started: u64,
}

/// The episode a reset starts.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeChoice {
    /// Its seed.
    pub seed: u64,
    /// Its set and index in it; `None` for a seed given outright.
    pub place: Option<(SeedSet, u64)>,
}

impl EpisodeSeeds {
    /// Seeds of `purpose` and `stream`; before any seeded reset the base seed is 0.
    pub fn new(purpose: SeedPurpose, stream: u64, offset: u64, stride: u64) -> Self {
        let set = SeedSet { purpose, base_seed: 0, stream };
        Self { offset, stride, set, started: 0 }
    }

    /// The next episode: the first of base seed `seed` when given, else the
    /// one after the last.
    pub fn next(&mut self, seed: Option<u64>) -> EpisodeChoice {
        if let Some(base_seed) = seed {
            self.set.base_seed = base_seed;
            self.started = 0;
        }
        let index = self.offset + self.started * self.stride;
        self.started += 1;
        EpisodeChoice { seed: self.set.episode_seed(index), place: Some((self.set, index)) }
    }
}
