//! The bookkeeping of a piecewise law's pieces (`docs/model.md` §5.1, §6.1): kinks `k_0 <
//! k_1 < …` of one argument, piece `j` between `k_{j−1}` and `k_j`, each kink met as an event.
//! A law states where its argument is against a kink through `above(k)`, positive above it
//! (`ω − k` for the engine speed, `ωT − c·ωI` for the converter's ratio without a division):
//! the events, which piece holds and which piece a state is on all read that one function, so
//! that a state an event put on a kink lies on the piece the event gave, to the last bit.

/// The first piece whose upper kink the argument is not above (kinks belong to the piece
/// below them).
#[inline]
pub fn piece_of(kinks: &[f64], above: impl Fn(f64) -> f64) -> usize {
    kinks
        .iter()
        .position(|&k| above(k) <= 0.0)
        .unwrap_or(kinks.len())
}

/// The two event functions of `piece`: the argument falling through its lower kink
/// (`−above(k_lo)`) and rising through its upper one (`above(k_hi)`); −1 where there is none.
#[inline]
pub fn events(kinks: &[f64], piece: usize, above: impl Fn(f64) -> f64) -> (f64, f64) {
    let n = kinks.len();
    (
        if piece > 0 && piece <= n {
            -above(kinks[piece - 1])
        } else {
            -1.0
        },
        if piece < n { above(kinks[piece]) } else { -1.0 },
    )
}

/// Whether `piece` holds, its kinks included: neither of its events is above zero.
#[inline]
pub fn holds(kinks: &[f64], piece: usize, above: impl Fn(f64) -> f64) -> bool {
    let (down, up) = events(kinks, piece, above);
    piece <= kinks.len() && down <= 0.0 && up <= 0.0
}

/// Whether a value `v` of the argument lies within the neighbouring pieces of `piece`
/// (between `k_{j−2}` and `k_{j+1}`): where that piece's extension past its kinks is read
/// (a step's stages ending on a kink overshoot it a little); beyond, the law as a whole is.
#[inline]
pub fn near(kinks: &[f64], piece: usize, v: f64) -> bool {
    let lo = if piece >= 2 {
        kinks[piece - 2]
    } else {
        f64::NEG_INFINITY
    };
    let hi = kinks.get(piece + 1).copied().unwrap_or(f64::INFINITY);
    v >= lo && v <= hi
}
