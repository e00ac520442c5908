//! Streaming moments with an exact, ordered merge.

/// Count, mean, sum of squared deviations, min and max of the finite values pushed.
///
/// Values are pushed with Welford's update and blocks are merged with Chan's formula
/// (Chan, Golub, LeVeque 1979); non-finite values are skipped, so `count` is the number of
/// finite values. Merging in a fixed order gives bit-identical results for any thread count.
/// The fields are closed to other crates (only [`push`](Self::push) and [`merge`](Self::merge)
/// keep them consistent); read them through the accessors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    /// The number of finite values.
    pub(crate) count: u64,
    /// Their mean.
    pub(crate) mean: f64,
    /// Their sum of squared deviations from the mean.
    pub(crate) m2: f64,
    /// Their minimum (+∞ when empty).
    pub(crate) min: f64,
    /// Their maximum (−∞ when empty).
    pub(crate) max: f64,
}

impl Default for Moments {
    fn default() -> Self {
        Moments { count: 0, mean: 0.0, m2: 0.0, min: f64::INFINITY, max: f64::NEG_INFINITY }
    }
}

impl Moments {
    /// Adds `x` if it is finite.
    #[inline]
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }

    /// Merges `other` (the values that come after this one's, in replica order).
    #[inline]
    pub fn merge(&mut self, other: &Moments) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *other;
            return;
        }
        let (na, nb) = (self.count as f64, other.count as f64);
        let n = na + nb;
        let delta = other.mean - self.mean;
        self.mean += delta * (nb / n);
        self.m2 += other.m2 + delta * delta * (na * nb / n);
        self.count += other.count;
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
    }

    /// The number of finite values.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The mean, NaN when empty.
    pub fn mean(&self) -> f64 {
        if self.count == 0 { f64::NAN } else { self.mean }
    }

    /// The unbiased variance m2 / (count − 1), NaN with fewer than two values.
    pub fn variance(&self) -> f64 {
        if self.count < 2 { f64::NAN } else { self.m2 / (self.count - 1) as f64 }
    }

    /// The standard error of the mean, √(variance / count).
    pub fn std_error(&self) -> f64 {
        (self.variance() / self.count as f64).sqrt()
    }

    /// The minimum, NaN when empty.
    pub fn min(&self) -> f64 {
        if self.count == 0 { f64::NAN } else { self.min }
    }

    /// The maximum, NaN when empty.
    pub fn max(&self) -> f64 {
        if self.count == 0 { f64::NAN } else { self.max }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_and_merge_agree_with_two_pass_formulas() {
        let xs: Vec<f64> = (0..1000).map(|i| ((i * 37 % 101) as f64).sin() * 3.0 + 1e3).collect();
        let mut all = Moments::default();
        xs.iter().for_each(|&x| all.push(x));
        let mut merged = Moments::default();
        for chunk in xs.chunks(64) {
            let mut b = Moments::default();
            chunk.iter().for_each(|&x| b.push(x));
            merged.merge(&b);
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        for m in [all, merged] {
            assert_eq!(m.count, 1000);
            assert!((m.mean() - mean).abs() <= 1e-12 * mean.abs());
            assert!((m.variance() - var).abs() <= 1e-10 * var);
            assert_eq!(m.min(), xs.iter().copied().fold(f64::INFINITY, f64::min));
            assert_eq!(m.max(), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        }
    }

    #[test]
    fn non_finite_values_are_not_counted() {
        let mut m = Moments::default();
        [1.0, f64::NAN, 3.0, f64::INFINITY].iter().for_each(|&x| m.push(x));
        assert_eq!((m.count, m.mean(), m.variance()), (2, 2.0, 2.0));
        let empty = Moments::default();
        assert!(empty.mean().is_nan() && empty.variance().is_nan() && empty.min().is_nan());
        let mut one = Moments::default();
        one.push(5.0);
        assert!(one.variance().is_nan());
        m.merge(&empty);
        assert_eq!(m.count, 2);
    }
}
