//! The checks of weights and animations, and of the numbers in them: every
//! value finite, sizes as their headers say.

use core::mem::MaybeUninit;

use crate::config::MAX_OBSERVATION_DIM;
use crate::transport::messages::{RenderHeader, WeightsHeader, GIF_SIGNATURE};

use super::reject::{Reject, RejectKind};

/// Checks a weights message's header against its slice: fingerprint,
/// sizes, finite normaliser statistics, a non-negative variance and count.
/// The weights themselves are checked once, by the learner before it
/// publishes them ([`all_finite`]), not again by every actor: that would
/// read every weight once per subscriber.
pub fn check_weights(
    header: &WeightsHeader,
    weights: &[f32],
    fingerprint: u64,
    observation_dim: usize,
    max_weights: u64,
) -> Result<(), Reject> {
    use RejectKind as K;
    if header.fingerprint != fingerprint {
        return Err(Reject::new(
            K::Fingerprint,
            format!("weights fingerprint {:016x}, the run's is {fingerprint:016x}", header.fingerprint),
        ));
    }
    if header.weight_count != weights.len() as u64 || header.weight_count > max_weights {
        return Err(Reject::new(
            K::Size,
            format!(
                "header says {} weights, slice has {}, max_weights {max_weights}",
                header.weight_count,
                weights.len()
            ),
        ));
    }
    let n = &header.normaliser;
    let stats_ok = n.count.is_finite()
        && n.count >= 0.0
        && n.mean.iter().all(|v| v.is_finite())
        && n.var.iter().all(|v| v.is_finite() && *v >= 0.0);
    if !stats_ok {
        return Err(Reject::new(K::NotFinite, "normaliser statistics are not finite, or a variance or count < 0"));
    }
    if n.mean[observation_dim.min(MAX_OBSERVATION_DIM)..].iter().any(|v| *v != 0.0) {
        return Err(Reject::new(K::Malformed, "normaliser mean is set beyond the observation dimension"));
    }
    let settings_ok = match n.enabled {
        0 => n.count == 0.0 && n.clip == 0.0 && n.epsilon == 0.0,
        1 => n.clip.is_finite() && n.clip > 0.0 && n.epsilon.is_finite() && n.epsilon > 0.0,
        _ => false,
    };
    if !settings_ok || n.reserved != 0 {
        return Err(Reject::new(
            K::Malformed,
            format!(
                "normaliser settings enabled = {}, clip = {}, epsilon = {}, reserved = {} are not a normaliser",
                n.enabled, n.clip, n.epsilon, n.reserved
            ),
        ));
    }
    Ok(())
}

/// Checks a rendered animation's header against its bytes: fingerprint,
/// actor id, the byte count (the slice's length, 1 to `max_render_bytes`)
/// and the GIF89a signature. The GIF itself is not decoded here: the
/// learner only stores it.
pub fn check_render(
    header: &RenderHeader,
    gif: &[u8],
    fingerprint: u64,
    max_actors: u64,
    max_render_bytes: u64,
) -> Result<(), Reject> {
    use RejectKind as K;
    if header.fingerprint != fingerprint {
        return Err(Reject::new(
            K::Fingerprint,
            format!("render fingerprint {:016x}, the run's is {fingerprint:016x}", header.fingerprint),
        ));
    }
    if u64::from(header.actor_id) >= max_actors {
        return Err(Reject::new(K::ActorId, format!("actor id {} >= max_actors {max_actors}", header.actor_id)));
    }
    if header.byte_count != gif.len() as u64 || header.byte_count == 0 || header.byte_count > max_render_bytes {
        return Err(Reject::new(
            K::Size,
            format!(
                "header says {} bytes, slice has {}, transport.max_render_bytes is {max_render_bytes}",
                header.byte_count,
                gif.len()
            ),
        ));
    }
    if !gif.starts_with(GIF_SIGNATURE) || header.frames == 0 {
        return Err(Reject::new(
            K::Malformed,
            format!("not a GIF89a animation (starts {:02x?}, {} frames)", &gif[..gif.len().min(6)], header.frames),
        ));
    }
    Ok(())
}

/// True if `x` is neither NaN nor infinite (branch-free, so loops vectorise).
#[inline(always)]
pub(super) fn finite(x: f32) -> bool {
    x.to_bits() & 0x7f80_0000 != 0x7f80_0000
}

/// True if every value of `values` is finite (no NaN, no infinity),
/// scanning in blocks without branches inside a block.
pub fn all_finite(values: &[f32]) -> bool {
    values.chunks(1024).all(|block| block.iter().fold(true, |ok, x| ok & finite(*x)))
}

/// Copies `src` into `dst` (of the same length) and returns true if every
/// value is finite: [`all_finite`] and the copy in one pass over memory.
///
/// # Panics
/// If the lengths differ.
pub fn copy_finite(dst: &mut [MaybeUninit<f32>], src: &[f32]) -> bool {
    assert_eq!(dst.len(), src.len(), "copy_finite: destination and source lengths differ");
    let mut ok = true;
    for (d, s) in dst.chunks_mut(1024).zip(src.chunks(1024)) {
        let mut block_ok = true;
        for (d, s) in d.iter_mut().zip(s) {
            d.write(*s);
            block_ok &= finite(*s);
        }
        ok &= block_ok;
    }
    ok
}
