//! What a proof draws over the field picture: the position boxes left undecided (outlines)
//! and the counterexample (its step and a mark at the start).

use super::search::FieldProof;
use crate::render::Overlay;

/// The overlay for one phase's proof: one closed outline per undecided box (position part),
/// the counterexample's step as a path and its start as a mark.
pub fn proof_overlay(proof: &FieldProof) -> Overlay {
    let mut o = Overlay::default();
    for b in &proof.unknown {
        let (lo, hi) = (b.p.lo, b.p.hi);
        o.paths
            .push(vec![lo, [hi[0], lo[1]], hi, [lo[0], hi[1]], lo]);
    }
    if let Some(cx) = &proof.counterexample {
        o.paths.push(vec![cx.p, cx.out.next.into()]);
        o.marks.push(cx.p);
    }
    o
}
