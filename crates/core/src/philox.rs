//! Philox4x32-10, the counter-based generator of Random123 (Salmon, Moraes, Dror, Shaw,
//! "Parallel random numbers: as easy as 1, 2, 3", SC 2011).
//!
//! A bijection of a 128-bit counter under a 64-bit key: ten rounds of two 32×32→64-bit
//! multiplications, with the Weyl key schedule between rounds.

const M0: u32 = 0xD251_1F53;
const M1: u32 = 0xCD9E_8D57;
const W0: u32 = 0x9E37_79B9;
const W1: u32 = 0xBB67_AE85;

#[inline(always)]
fn mulhilo(a: u32, b: u32) -> (u32, u32) {
    let p = u64::from(a) * u64::from(b);
    ((p >> 32) as u32, p as u32)
}

#[inline(always)]
fn round(c: [u32; 4], k: [u32; 2]) -> [u32; 4] {
    let (hi0, lo0) = mulhilo(M0, c[0]);
    let (hi1, lo1) = mulhilo(M1, c[2]);
    [hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0]
}

/// One block of Philox4x32-10: the four output words for `counter` under `key`.
#[inline]
pub fn philox4x32_10(counter: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    let mut c = counter;
    let mut k = key;
    c = round(c, k);
    for _ in 1..10 {
        k = [k[0].wrapping_add(W0), k[1].wrapping_add(W1)];
        c = round(c, k);
    }
    c
}

/// Four blocks of Philox4x32-10 at once, `LANES` independent counters under one key: the
/// same values as four calls of [`philox4x32_10`], computed round by round across the lanes
/// so the multiplications pipeline (and vectorise).
#[inline]
pub fn philox4x32_10_lanes<const LANES: usize>(
    counters: [[u32; 4]; LANES],
    key: [u32; 2],
) -> [[u32; 4]; LANES] {
    let mut c = counters;
    let mut k = key;
    for r in 0..10 {
        if r > 0 {
            k = [k[0].wrapping_add(W0), k[1].wrapping_add(W1)];
        }
        for lane in c.iter_mut() {
            *lane = round(*lane, k);
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published known-answer vectors of Random123 (`kat_vectors`, philox4x32 10).
    #[test]
    fn random123_known_answers() {
        let cases: [([u32; 4], [u32; 2], [u32; 4]); 3] = [
            ([0; 4], [0; 2], [0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8]),
            ([u32::MAX; 4], [u32::MAX; 2], [0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd]),
            (
                [0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344],
                [0xa4093822, 0x299f31d0],
                [0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1],
            ),
        ];
        for (ctr, key, want) in cases {
            assert_eq!(philox4x32_10(ctr, key), want, "counter {ctr:08x?} key {key:08x?}");
            assert_eq!(philox4x32_10_lanes([ctr; 3], key), [want; 3], "lanes");
        }
    }
}
