//! Fixed-bin histograms of the final-time distributions.

use libm::erfc;

/// Bins per histogram.
pub const BINS: usize = 60;
/// The histogram covers the predicted mean ± `HALF_WIDTH` predicted standard deviations.
pub const HALF_WIDTH: f64 = 6.0;

/// Φ, the standard normal distribution function.
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// A histogram with bins fixed in advance from the predicted Gaussian law N(mean, sd²), so
/// blocks add their counts exactly. Without a usable prediction (sd = 0 or not finite) it has
/// no bins. The fields are closed to other crates (the bins are fixed by [`Histogram::new`]);
/// read them through [`rows`](Histogram::rows), [`counts`](Histogram::counts) and
/// [`total`](Histogram::total).
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    /// The predicted mean.
    pub(crate) mean: f64,
    /// The predicted standard deviation.
    pub(crate) sd: f64,
    /// The count per bin.
    pub(crate) counts: Vec<u64>,
    /// The number of finite values seen, inside the bins or not.
    pub(crate) total: u64,
}

impl Histogram {
    /// An empty histogram over mean ± 6 sd.
    pub fn new(mean: f64, sd: f64) -> Self {
        let usable = mean.is_finite() && sd.is_finite() && sd > 0.0;
        Histogram { mean, sd, counts: vec![0; if usable { BINS } else { 0 }], total: 0 }
    }

    /// The count per bin (none without a usable prediction).
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// The number of finite values seen, inside the bins or not.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The lower edge of bin `i`.
    pub fn edge(&self, i: usize) -> f64 {
        self.mean + self.sd * HALF_WIDTH * (2.0 * i as f64 / BINS as f64 - 1.0)
    }

    /// Counts `x` when finite.
    #[inline]
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        self.total += 1;
        if self.counts.is_empty() {
            return;
        }
        let u = ((x - self.mean) / (self.sd * HALF_WIDTH) + 1.0) * 0.5 * BINS as f64;
        if u >= 0.0 && u < BINS as f64 {
            self.counts[u as usize] += 1;
        }
    }

    /// Adds the counts of `other` (same bins).
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.total += other.total;
    }

    /// The rows (bin_lo, bin_hi, count, density, theory_density): density is count / (total ×
    /// width), so it integrates to the fraction inside the range; theory_density is the mean
    /// of the predicted Gaussian density over the bin.
    pub fn rows(&self) -> Vec<(f64, f64, u64, f64, f64)> {
        (0..self.counts.len())
            .map(|i| {
                let (lo, hi) = (self.edge(i), self.edge(i + 1));
                let w = hi - lo;
                let theory = (normal_cdf((hi - self.mean) / self.sd)
                    - normal_cdf((lo - self.mean) / self.sd))
                    / w;
                let density = self.counts[i] as f64 / (self.total.max(1) as f64 * w);
                (lo, hi, self.counts[i], density, theory)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_and_densities() {
        let mut h = Histogram::new(1.0, 0.5);
        for x in [1.0, 1.01, 0.99, 100.0, f64::NAN] {
            h.push(x);
        }
        assert_eq!(h.total, 4);
        assert_eq!(h.counts.iter().sum::<u64>(), 3);
        assert_eq!((h.edge(0), h.edge(BINS)), (-2.0, 4.0));
        assert_eq!(h.counts[BINS / 2] + h.counts[BINS / 2 - 1], 3);
        let rows = h.rows();
        let mass: f64 = rows.iter().map(|r| r.4 * (r.1 - r.0)).sum();
        assert!((mass - (1.0 - 2.0 * normal_cdf(-6.0))).abs() < 1e-12);
        assert!(Histogram::new(0.0, 0.0).counts.is_empty());
        // libm's erfc (musl) is accurate to about 1 ulp; the 97.5% quantile to 16 digits.
        let q = normal_cdf(1.959963984540054);
        assert!((q - 0.975).abs() < 1e-14, "Φ(1.96) = {q}");
    }
}
