//! The Fourier modes ẑ_j = Σ_n (p_n − p̄) ω^{−jn} of the `wave_speed` estimator, eight modes at
//! a time.
//!
//! Each mode's sums are those of the first implementation (one mode at a time, kept as the
//! reference in the tests): for each of re and im, four partial sums over the vehicles
//! n ≡ 0, 1, 2, 3 (mod 4) of the first 4⌊N/4⌋, each in vehicle order, a tail over the rest
//! in vehicle order, then (s₀ + s₁) + (s₂ + s₃) + tail, and im = −Σ (p_n − p̄) sin. The same
//! IEEE operations (no fused multiply-add) in the same order per mode, so the bits do not
//! depend on how many modes share a vector, nor on the instruction set: the modes are only
//! laid side by side, so that one vector operation advances eight modes. The instruction set
//! is [`Isa::current`] (so `PHCF_KERNEL` chooses it, as for every kernel).

use phcf_core::Isa;

/// Modes per group: one AVX-512 vector of f64.
pub const GROUP: usize = 8;

/// The table of the modes j = 1..=J of a ring of N vehicles, in groups of [`GROUP`] modes (the
/// last padded with zeros): at ((g N + n) 2 + c) GROUP + m, cos (c = 0) or sin (c = 1) of
/// 2π j n / N for mode j = g GROUP + m + 1.
pub fn table(
    modes: usize,
    vehicles: usize,
    angle: impl Fn(usize, usize) -> (f64, f64),
) -> Vec<f64> {
    let groups = modes.div_ceil(GROUP);
    let mut t = vec![0.0; groups * vehicles * 2 * GROUP];
    for j in 1..=modes {
        let (g, m) = ((j - 1) / GROUP, (j - 1) % GROUP);
        for n in 0..vehicles {
            let (sin, cos) = angle(j, n);
            t[((g * vehicles + n) * 2) * GROUP + m] = cos;
            t[((g * vehicles + n) * 2 + 1) * GROUP + m] = sin;
        }
    }
    t
}

/// (re ẑ_j, im ẑ_j) of the modes j = 1..=`out.len()` of the speeds `p` (mean `pbar`), from the
/// [`table`] of those modes, into `out`.
pub fn modes(table: &[f64], p: &[f64], pbar: f64, out: &mut [[f64; 2]]) {
    assert_eq!(table.len(), out.len().div_ceil(GROUP) * p.len() * 2 * GROUP, "table of the modes");
    match Isa::current() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::current` is supported on this machine, and `Isa::Avx512` guarantees
        // AVX-512F.
        Isa::Avx512 => unsafe { modes_avx512(table, p, pbar, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above; `Isa::Avx2` guarantees AVX.
        Isa::Avx2 => unsafe { modes_avx(table, p, pbar, out) },
        _ => modes_body(table, p, pbar, out),
    }
}

/// [`modes_body`] compiled for AVX-512F (the same operations, one vector per group).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn modes_avx512(table: &[f64], p: &[f64], pbar: f64, out: &mut [[f64; 2]]) {
    modes_body(table, p, pbar, out);
}

/// [`modes_body`] compiled for AVX (the same operations, two vectors per group).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn modes_avx(table: &[f64], p: &[f64], pbar: f64, out: &mut [[f64; 2]]) {
    modes_body(table, p, pbar, out);
}

#[inline(always)]
fn modes_body(table: &[f64], p: &[f64], pbar: f64, out: &mut [[f64; 2]]) {
    let n = p.len();
    let full = n / 4 * 4;
    for (tab, out) in table.chunks_exact(n * 2 * GROUP).zip(out.chunks_mut(GROUP)) {
        let mut re = [[0.0f64; GROUP]; 4];
        let mut im = [[0.0f64; GROUP]; 4];
        let (body, tail) = tab.split_at(full * 2 * GROUP);
        for (quad, pq) in body.chunks_exact(4 * 2 * GROUP).zip(p[..full].chunks_exact(4)) {
            for k in 0..4 {
                let d = pq[k] - pbar;
                let row = &quad[k * 2 * GROUP..(k + 1) * 2 * GROUP];
                for m in 0..GROUP {
                    re[k][m] += d * row[m];
                    im[k][m] += d * row[GROUP + m];
                }
            }
        }
        let (mut tre, mut tim) = ([0.0f64; GROUP], [0.0f64; GROUP]);
        for (row, &pn) in tail.chunks_exact(2 * GROUP).zip(&p[full..]) {
            let d = pn - pbar;
            for m in 0..GROUP {
                tre[m] += d * row[m];
                tim[m] += d * row[GROUP + m];
            }
        }
        for (m, o) in out.iter_mut().enumerate() {
            let r = (re[0][m] + re[1][m]) + (re[2][m] + re[3][m]) + tre[m];
            let i = (im[0][m] + im[1][m]) + (im[2][m] + im[3][m]) + tim[m];
            *o = [r, -i];
        }
    }
}

/// Replicas side by side in [`modes_lanes`] (the exact block's lanes).
pub const LANES: usize = 8;

/// [`modes`] of [`LANES`] replicas at once: `speeds[n][l]` is p_n of lane l and `pbar[l]` its
/// mean; (re ẑ_j, im ẑ_j) of lane l into `out[j − 1][0][l]` and `out[j − 1][1][l]`, for
/// j = 1..=`out.len()`. One mode at a time, the lanes side by side: each lane's operations
/// are those of [`modes`] (the same products of the same table entries, summed in the same
/// order), so the bits are the same.
pub fn modes_lanes(
    table: &[f64],
    speeds: &[[f64; LANES]],
    pbar: &[f64; LANES],
    out: &mut [[[f64; LANES]; 2]],
) {
    assert_eq!(table.len(), out.len().div_ceil(GROUP) * speeds.len() * 2 * GROUP, "table");
    match Isa::current() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::current` is supported on this machine, and `Isa::Avx512` guarantees
        // AVX-512F.
        Isa::Avx512 => unsafe { lanes_avx512(table, speeds, pbar, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above; `Isa::Avx2` guarantees AVX.
        Isa::Avx2 => unsafe { lanes_avx(table, speeds, pbar, out) },
        _ => lanes_body(table, speeds, pbar, out),
    }
}

/// [`lanes_body`] compiled for AVX-512F (the same operations, one vector per mode and sum).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn lanes_avx512(
    table: &[f64],
    speeds: &[[f64; LANES]],
    pbar: &[f64; LANES],
    out: &mut [[[f64; LANES]; 2]],
) {
    lanes_body(table, speeds, pbar, out);
}

/// [`lanes_body`] compiled for AVX (the same operations, two vectors per mode and sum).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn lanes_avx(
    table: &[f64],
    speeds: &[[f64; LANES]],
    pbar: &[f64; LANES],
    out: &mut [[[f64; LANES]; 2]],
) {
    lanes_body(table, speeds, pbar, out);
}

#[inline(always)]
fn lanes_body(
    table: &[f64],
    speeds: &[[f64; LANES]],
    pbar: &[f64; LANES],
    out: &mut [[[f64; LANES]; 2]],
) {
    let n = speeds.len();
    let full = n / 4 * 4;
    for (j, o) in out.iter_mut().enumerate() {
        let (g, m) = (j / GROUP, j % GROUP);
        let tab = &table[g * n * 2 * GROUP..(g + 1) * n * 2 * GROUP];
        let entry = |k: usize, c: usize| tab[(k * 2 + c) * GROUP + m];
        let mut re = [[0.0f64; LANES]; 4];
        let mut im = [[0.0f64; LANES]; 4];
        for q in (0..full).step_by(4) {
            for k in 0..4 {
                let (c, s) = (entry(q + k, 0), entry(q + k, 1));
                let p = &speeds[q + k];
                for l in 0..LANES {
                    let d = p[l] - pbar[l];
                    re[k][l] += d * c;
                    im[k][l] += d * s;
                }
            }
        }
        let (mut tre, mut tim) = ([0.0f64; LANES], [0.0f64; LANES]);
        for (k, p) in speeds.iter().enumerate().skip(full) {
            let (c, s) = (entry(k, 0), entry(k, 1));
            for l in 0..LANES {
                let d = p[l] - pbar[l];
                tre[l] += d * c;
                tim[l] += d * s;
            }
        }
        for l in 0..LANES {
            o[0][l] = (re[0][l] + re[1][l]) + (re[2][l] + re[3][l]) + tre[l];
            o[1][l] = -((im[0][l] + im[1][l]) + (im[2][l] + im[3][l]) + tim[l]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phcf_core::ReplicaStream;

    /// Σ_n (p_n − p̄) t_n as the first implementation computed it, one mode at a time: four
    /// interleaved partial sums, added in a fixed order.
    fn dot_deviations(p: &[f64], pbar: f64, t: &[f64]) -> f64 {
        let mut acc = [0.0f64; 4];
        let (pc, pr) = p.as_chunks::<4>();
        let (tc, tr) = t.as_chunks::<4>();
        for (pq, tq) in pc.iter().zip(tc) {
            for k in 0..4 {
                acc[k] += (pq[k] - pbar) * tq[k];
            }
        }
        let mut tail = 0.0;
        for (&pn, &tn) in pr.iter().zip(tr) {
            tail += (pn - pbar) * tn;
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
    }

    fn angle(n: usize) -> impl Fn(usize, usize) -> (f64, f64) {
        move |j, k| (std::f64::consts::TAU * ((j * k) % n) as f64 / n as f64).sin_cos()
    }

    /// Every mode of every ring size (N = 2 … 67, and 1000; J = ⌊N/2⌋ up to 32, so full,
    /// partial and several groups; N mod 4 = 0 … 3) equals the first implementation bit for
    /// bit, on every instruction set this machine runs.
    #[test]
    fn the_modes_side_by_side_equal_one_mode_at_a_time() {
        for n in (2..=67).chain([1000]) {
            let modes_n = (n / 2).min(32);
            let mut p = vec![0.0; n];
            ReplicaStream::new(n as u64, 3).fill_step(&mut p);
            let pbar = p.iter().sum::<f64>() / n as f64;
            let t = table(modes_n, n, angle(n));
            let want: Vec<[f64; 2]> = (1..=modes_n)
                .map(|j| {
                    let row = |c: usize| -> Vec<f64> {
                        (0..n)
                            .map(|k| if c == 0 { angle(n)(j, k).1 } else { angle(n)(j, k).0 })
                            .collect()
                    };
                    [dot_deviations(&p, pbar, &row(0)), -dot_deviations(&p, pbar, &row(1))]
                })
                .collect();
            let bits = |v: &[[f64; 2]]| -> Vec<[u64; 2]> {
                v.iter().map(|z| [z[0].to_bits(), z[1].to_bits()]).collect()
            };
            let mut got = vec![[0.0; 2]; modes_n];
            modes(&t, &p, pbar, &mut got);
            assert_eq!(bits(&got), bits(&want), "N = {n}");
            modes_body(&t, &p, pbar, &mut got);
            assert_eq!(bits(&got), bits(&want), "N = {n}, portable");
            // Eight replicas side by side: lane l has the speeds p_k + l·0.37 (its own mean).
            let lanes: Vec<[f64; LANES]> =
                p.iter().map(|&x| std::array::from_fn(|l| x + l as f64 * 0.37)).collect();
            let means: [f64; LANES] =
                std::array::from_fn(|l| lanes.iter().map(|row| row[l]).sum::<f64>() / n as f64);
            let mut side = vec![[[0.0; LANES]; 2]; modes_n];
            for pass in 0..2 {
                if pass == 0 {
                    modes_lanes(&t, &lanes, &means, &mut side);
                } else {
                    lanes_body(&t, &lanes, &means, &mut side);
                }
                for l in 0..LANES {
                    let column: Vec<f64> = lanes.iter().map(|row| row[l]).collect();
                    modes(&t, &column, means[l], &mut got);
                    let lane: Vec<[f64; 2]> = side.iter().map(|z| [z[0][l], z[1][l]]).collect();
                    assert_eq!(bits(&lane), bits(&got), "N = {n}, lane {l}, pass {pass}");
                }
            }
        }
    }
}
