//! Episode seeds: every episode of grasp starts from one u64 seed (the
//! environment's reset draws the start from it), and every seed belongs to
//! a [`SeedSet`] whose [`SeedPurpose`] says what the episode is for.
//!
//! Sets of different purposes never share a seed, by construction: the top
//! two bits of a seed are its purpose, so a training episode can never
//! repeat an evaluation's start, nor the stopping evaluations the final one's.
//! Within one set, episode `i` maps to its seed through a bijection of the
//! remaining 62 bits, so a set's episodes are distinct too. The learner
//! decides which set an evaluation uses and sends it with the request; the
//! actors derive the seeds; `summary.json` records the sets.

use serde::{Deserialize, Serialize};

/// What a set of episodes is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SeedPurpose {
    /// The episodes an actor trains on.
    Training,
    /// The evaluations during training that decide when to stop.
    Evaluation,
    /// The final evaluation of a run (its reported result): held out from
    /// training and from every stopping decision.
    FinalEvaluation,
    /// Studies outside training: `actor eval`, sweeps.
    Study,
}

impl SeedPurpose {
    /// Every purpose.
    pub const ALL: [SeedPurpose; 4] = [Self::Training, Self::Evaluation, Self::FinalEvaluation, Self::Study];

    /// The purpose's value on the wire and in a seed's top two bits.
    pub const fn wire(self) -> u32 {
        match self {
            Self::Training => 0,
            Self::Evaluation => 1,
            Self::FinalEvaluation => 2,
            Self::Study => 3,
        }
    }

    /// The purpose of a wire value, if known.
    pub const fn from_wire(value: u32) -> Option<Self> {
        match value {
            0 => Some(Self::Training),
            1 => Some(Self::Evaluation),
            2 => Some(Self::FinalEvaluation),
            3 => Some(Self::Study),
            _ => None,
        }
    }
}

/// A set of episode seeds: a purpose, a base seed (a config value or a
/// command-line seed) and a stream (the actor id for training, 1 for the
/// stop's check of the report's scene, else 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedSet {
    /// What the episodes are for.
    pub purpose: SeedPurpose,
    /// The base seed.
    pub base_seed: u64,
    /// The stream within the base seed (training: the actor id; the stop's
    /// check of the report's scene: 1).
    pub stream: u64,
}

const LOW_BITS: u64 = (1 << 62) - 1;
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

impl SeedSet {
    /// Actor `actor_id`'s training episodes, from `training.actor_seed` (or `actor run --seed`).
    pub fn training(actor_seed: u64, actor_id: u32) -> Self {
        Self { purpose: SeedPurpose::Training, base_seed: actor_seed, stream: u64::from(actor_id) }
    }

    /// The evaluations during training, from `training.eval_seed`: every one
    /// runs episodes `0..training.eval_episodes` of this set, so they compare
    /// versions on the same starts.
    pub fn evaluation(eval_seed: u64) -> Self {
        Self { purpose: SeedPurpose::Evaluation, base_seed: eval_seed, stream: 0 }
    }

    /// The stop's check of the report's scene
    /// (`training.stop_fixed_scene_frictions`), from `training.eval_seed`:
    /// a stopping decision's set, so of the evaluation purpose, in its own
    /// stream (1) so that its episodes are not the stopping evaluations'.
    pub fn fixed_scene_stopping(eval_seed: u64) -> Self {
        Self { purpose: SeedPurpose::Evaluation, base_seed: eval_seed, stream: 1 }
    }

    /// The final evaluation, from `training.eval_seed`: disjoint from
    /// [`evaluation`](Self::evaluation)'s and from every training seed.
    pub fn final_evaluation(eval_seed: u64) -> Self {
        Self { purpose: SeedPurpose::FinalEvaluation, base_seed: eval_seed, stream: 0 }
    }

    /// Studies (`actor eval --seed`, sweeps).
    pub fn study(seed: u64) -> Self {
        Self { purpose: SeedPurpose::Study, base_seed: seed, stream: 0 }
    }

    /// The seed of episode `index` of this set: the purpose in the top two
    /// bits, a bijective mix of (set, index) in the other 62, so distinct
    /// indices of a set give distinct seeds and sets of other purposes never
    /// meet. The same on every machine.
    pub fn episode_seed(&self, index: u64) -> u64 {
        // The purpose enters the mix too, so the sets differ in every bit, not only the top two.
        let purpose = u64::from(self.purpose.wire()).wrapping_mul(GOLDEN).rotate_left(17);
        let start = mix62(mix62(self.base_seed ^ purpose) ^ self.stream.wrapping_mul(GOLDEN));
        let x = start.wrapping_add(index.wrapping_mul(GOLDEN)) & LOW_BITS;
        (u64::from(self.purpose.wire()) << 62) | mix62(x)
    }

    /// A seed's purpose (its top two bits).
    pub fn purpose_of(seed: u64) -> SeedPurpose {
        SeedPurpose::from_wire((seed >> 62) as u32).expect("two bits hold one of four purposes")
    }
}

/// SplitMix64's finaliser restricted to 62 bits: each step (xor-shift right,
/// multiplication by an odd constant modulo 2^62) is a bijection of [0, 2^62).
fn mix62(x: u64) -> u64 {
    let mut z = x & LOW_BITS;
    z = ((z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9)) & LOW_BITS;
    z = ((z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB)) & LOW_BITS;
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use super::*;

    /// A run's sets with the presets' seeds: 8 actors' training episodes, the
    /// stopping evaluations and the final one, plus a study: no two episodes
    /// anywhere share a seed.
    #[test]
    fn no_two_episodes_of_a_run_share_a_seed() {
        let mut sets: Vec<(SeedSet, u64)> = (0..8).map(|a| (SeedSet::training(7, a), 20_000)).collect();
        sets.push((SeedSet::evaluation(1000), 1000));
        sets.push((SeedSet::fixed_scene_stopping(1000), 1000));
        sets.push((SeedSet::final_evaluation(1000), 1000));
        sets.push((SeedSet::study(7), 1000));
        // The same base seed for training and evaluation must not matter either.
        sets.push((SeedSet::training(1000, 0), 20_000));
        let mut seen = HashSet::new();
        for (set, n) in &sets {
            for i in 0..*n {
                let seed = set.episode_seed(i);
                assert_eq!(SeedSet::purpose_of(seed), set.purpose);
                assert!(seen.insert(seed), "{set:?} episode {i} repeats seed {seed:#x}");
            }
        }
    }

    #[test]
    fn seeds_are_stable_across_builds() {
        // Pinned: a change here changes every episode of every run (and
        // every number measured on them); change the pins only on purpose.
        let pins = [
            (SeedSet::training(7, 1).episode_seed(0), 0x10fd64e856d02bf5),
            (SeedSet::evaluation(1000).episode_seed(3), 0x66b6457499e82695),
            (SeedSet::final_evaluation(1000).episode_seed(3), 0xab893b35297f38d7),
            (SeedSet::study(7).episode_seed(199), 0xd62619d1df212b2b),
        ];
        for (i, (now, pinned)) in pins.iter().enumerate() {
            assert_eq!(now, pinned, "pin {i}: the seed is {now:#018x}, pinned {pinned:#018x}");
        }
    }
}
