//! Straight-line least squares, y ≈ a + b x: ordinary ([`ols`]) and weighted ([`wls`]), each with
//! the standard error of its slope b. The one fit of the weak orders (`phcf convergence`, the
//! weak-order tests) and of Giles' MLMC exponents α, β, γ.

/// A fitted slope and its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slope {
    /// b.
    pub slope: f64,
    /// Its standard error (NaN when it is not defined).
    pub std_error: f64,
}

/// The ordinary least-squares slope of y on x, b = Σ(x − x̄)(y − ȳ)/Σ(x − x̄)², and its residual
/// standard error √(RSS/((n − 2)·Σ(x − x̄)²)) with RSS = Σ(y − ȳ − b(x − x̄))² (NaN with n ≤ 2
/// points; the slope is NaN with fewer than two).
pub fn ols(x: &[f64], y: &[f64]) -> Slope {
    if x.len() < 2 {
        return Slope { slope: f64::NAN, std_error: f64::NAN };
    }
    let n = x.len() as f64;
    let (xm, ym) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - xm) * (b - ym)).sum();
    let sxx: f64 = x.iter().map(|a| (a - xm) * (a - xm)).sum();
    let slope = sxy / sxx;
    let rss: f64 = x.iter().zip(y).map(|(x, y)| (y - ym - slope * (x - xm)).powi(2)).sum();
    let std_error = if x.len() > 2 { (rss / (n - 2.0) / sxx).sqrt() } else { f64::NAN };
    Slope { slope, std_error }
}

/// The weighted least-squares slope of y on x with weights w,
/// b = Σw(x − x̄_w)(y − ȳ_w)/Σw(x − x̄_w)² with the weighted means x̄_w = Σwx/Σw, ȳ_w, and its
/// standard error 1/√(Σw(x − x̄_w)²) when the weights are the inverse variances of the y's.
/// NaN with fewer than two points.
pub fn wls(x: &[f64], y: &[f64], w: &[f64]) -> Slope {
    if x.len() < 2 {
        return Slope { slope: f64::NAN, std_error: f64::NAN };
    }
    let sw: f64 = w.iter().sum();
    let xm = x.iter().zip(w).map(|(x, w)| x * w).sum::<f64>() / sw;
    let ym = y.iter().zip(w).map(|(y, w)| y * w).sum::<f64>() / sw;
    let sxx: f64 = x.iter().zip(w).map(|(x, w)| w * (x - xm) * (x - xm)).sum();
    let sxy: f64 = x.iter().zip(y).zip(w).map(|((x, y), w)| w * (x - xm) * (y - ym)).sum();
    Slope { slope: sxy / sxx, std_error: 1.0 / sxx.sqrt() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wls_of_an_exact_power_law_and_its_standard_error() {
        let x: Vec<f64> = [0.1f64, 0.05, 0.025].iter().map(|d| d.ln()).collect();
        let y: Vec<f64> = x.iter().map(|x| 3.0 + 1.5 * x).collect();
        let f = wls(&x, &y, &[1.0, 4.0, 1.0]);
        assert!((f.slope - 1.5).abs() < 1e-12);
        // x̄_w = x₁ (the points are symmetric about it in log space); Σw(x − x̄)² = 2 ln²2.
        let want = 1.0 / (2.0 * 2f64.ln().powi(2)).sqrt();
        assert!((f.std_error - want).abs() < 1e-12, "{f:?} vs {want}");
        assert!(wls(&x[..1], &y[..1], &[1.0]).slope.is_nan());
    }

    #[test]
    fn wls_by_hand() {
        // x = 0, 1, 2, y = 0, 1, 3, w = 1, 2, 1: Σw = 4, x̄_w = 1, ȳ_w = (0 + 2 + 3)/4 = 5/4;
        // Σw(x − 1)² = 2, Σw(x − 1)(y − 5/4) = 5/4 + 0 + 7/4 = 3: b = 3/2, SE = 1/√2.
        let f = wls(&[0.0, 1.0, 2.0], &[0.0, 1.0, 3.0], &[1.0, 2.0, 1.0]);
        assert!((f.slope - 1.5).abs() < 1e-15 && (f.std_error - 0.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn ols_by_hand_with_its_residual_standard_error() {
        // x = 0, 1, 2, 3, y = 0, 1, 1, 3: x̄ = 3/2, ȳ = 5/4, Sxx = 5, Sxy = 9/2, b = 9/10;
        // residuals y − ȳ − b(x − x̄) = 0.1, 0.2, −0.7, 0.4: RSS = 0.7, SE = √(0.7/2/5).
        let f = ols(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 1.0, 3.0]);
        assert!((f.slope - 0.9).abs() < 1e-15, "{f:?}");
        assert!((f.std_error - 0.07f64.sqrt()).abs() < 1e-14, "{f:?}");
        // Two points: the line passes through both, no residual degrees of freedom.
        let two = ols(&[1.0, 3.0], &[2.0, 6.0]);
        assert_eq!(two.slope, 2.0);
        assert!(two.std_error.is_nan());
        assert!(ols(&[1.0], &[2.0]).slope.is_nan());
    }

    #[test]
    fn ols_is_wls_with_unit_weights_to_the_bit() {
        let x = [0.3f64, -1.7, 2.2, 0.9, 5.1];
        let y = [1.1f64, 0.4, -2.6, 3.3, 0.25];
        assert_eq!(ols(&x, &y).slope.to_bits(), wls(&x, &y, &[1.0; 5]).slope.to_bits());
    }
}
