//! The zero line of a function sampled on a square grid, by marching squares (the `contour`
//! crate, with linear interpolation along the edges).

use contour::ContourBuilder;

/// The threshold: the crate's inside is `value >= threshold`; the smallest positive number
/// makes it `value > 0`, so an exact 0 (the margin of the mean speed's zero eigenvalue) is
/// outside, not stable, as phcf-theory says.
const ABOVE_ZERO: f64 = f64::from_bits(1);

/// The `i`-th of `n` evenly spaced points from `r.0` to `r.1`.
pub(crate) fn lin(r: (f64, f64), i: usize, n: usize) -> f64 {
    r.0 + (r.1 - r.0) * i as f64 / (n - 1) as f64
}

/// The zero line of `f`, sampled at `f[i][j]` on the n × n grid spanning `x` × `y`, as
/// polylines: on each edge of a grid square whose ends are on either side of 0, the linear
/// interpolate of the zero, joined square to square. An edge with a NaN end has no point.
///
/// The crate pads the grid with values below the threshold, so that its lines are closed
/// rings; where the inside reaches the grid's border, a ring runs along it half a cell outside
/// the samples (the crate's coordinates put sample i at i + 0.5, the border at 0 and n). Those
/// points are not on the zero line, and neither are the points interpolated towards a NaN:
/// each ring is cut there into the pieces that are.
pub(crate) fn zero_line(x: (f64, f64), y: (f64, f64), f: &[Vec<f64>]) -> Vec<Vec<(f64, f64)>> {
    let n = f.len();
    if n < 2 {
        return Vec::new();
    }
    // The crate's grid is row-major, value (column i, row j) at j·n + i.
    let values: Vec<f64> = (0..n).flat_map(|j| f.iter().map(move |col| col[j])).collect();
    let lines = ContourBuilder::new(n, n, true)
        .lines(&values, &[ABOVE_ZERO])
        .expect("n × n values for an n × n grid");
    let edge = n as f64;
    let off = |p: &contour::Pt| {
        !(p.x.is_finite() && p.y.is_finite())
            || p.x == 0.0
            || p.y == 0.0
            || p.x == edge
            || p.y == edge
    };
    let step = |r: (f64, f64)| (r.1 - r.0) / (n - 1) as f64;
    let at = |p: &contour::Pt| (x.0 + (p.x - 0.5) * step(x), y.0 + (p.y - 0.5) * step(y));
    let mut pieces = Vec::new();
    for ring in lines.iter().flat_map(|l| &l.geometry().0) {
        let pts = &ring.0;
        let Some(start) = pts.iter().position(off) else {
            pieces.push(pts.iter().map(at).collect());
            continue;
        };
        // A closed ring (its last point is its first), walked from a point off the line.
        let len = pts.len() - 1;
        let mut piece: Vec<(f64, f64)> = Vec::new();
        for p in (0..len).map(|k| &pts[(start + k) % len]) {
            if off(p) {
                if piece.len() > 1 {
                    pieces.push(std::mem::take(&mut piece));
                }
                piece.clear();
            } else {
                piece.push(at(p));
            }
        }
        if piece.len() > 1 {
            pieces.push(piece);
        }
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagram::FINE;

    /// The seed's sufficient boundary γT + 2(αT)² = 2 at α = 0.5, traced on the diagram's grid,
    /// lies on the exact curve T(γ) = −γ + √(γ² + 4) (the positive root of T²/2 + γT − 2 = 0)
    /// to within the interpolation error of a grid step, and crosses the whole γ range.
    #[test]
    fn the_zero_line_lies_on_the_sufficient_boundary() {
        let (x, y) = ((0.1, 2.3), (0.3, 2.5));
        let f: Vec<Vec<f64>> = (0..FINE)
            .map(|i| {
                let g = lin(x, i, FINE);
                (0..FINE)
                    .map(|j| {
                        let t = lin(y, j, FINE);
                        g * t + 0.5 * t * t - 2.0
                    })
                    .collect()
            })
            .collect();
        let segs = zero_line(x, y, &f);
        let h = (y.1 - y.0) / (FINE - 1) as f64;
        // Along γ, f is linear: crossings there are exact. Along T, linear interpolation errs
        // by at most (h²/8)·|∂²f/∂T²| = h²/8 in value, so by h²/8 / min|∂f/∂T| in T, with
        // ∂f/∂T = γ + T ≥ 2 on the curve: h²/16. Checked against h² (no rounding worry).
        for (g, t) in segs.iter().flatten() {
            let exact = -g + (g * g + 4.0).sqrt();
            assert!((t - exact).abs() < h * h, "γ = {g}: T = {t}, exact {exact}");
        }
        let xs: Vec<f64> = segs.iter().flatten().map(|p| p.0).collect();
        let span = xs.iter().cloned().fold(f64::INFINITY, f64::min)
            ..xs.iter().cloned().fold(0.0, f64::max);
        assert!(span.start < x.0 + 0.02 && span.end > x.1 - 0.02, "{span:?}");
        assert!(zero_line(x, y, &vec![vec![1.0; FINE]; FINE]).is_empty());
    }

    /// f = i − 2.5 on a 6 × 6 grid over [0, 5]²: the zero line is x = 2.5 from y = 0 to 5,
    /// one straight polyline, whether the last column is NaN or not; nothing runs along the
    /// border the crate pads the grid with, nor towards the NaN samples. A function that is 0
    /// everywhere is not above 0 anywhere: no line.
    #[test]
    fn the_zero_line_leaves_out_the_border_and_the_nan_samples() {
        let r = (0.0, 5.0);
        for nan_column in [false, true] {
            let f: Vec<Vec<f64>> = (0..6)
                .map(|i| {
                    let v = if nan_column && i == 5 { f64::NAN } else { i as f64 - 2.5 };
                    vec![v; 6]
                })
                .collect();
            let lines = zero_line(r, r, &f);
            assert_eq!(lines.len(), 1, "{lines:?}");
            let mut ys: Vec<f64> = lines[0].iter().map(|p| p.1).collect();
            assert!(lines[0].iter().all(|p| p.0 == 2.5), "{lines:?}");
            ys.sort_by(f64::total_cmp);
            assert_eq!(ys, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        }
        assert!(zero_line(r, r, &vec![vec![0.0; 6]; 6]).is_empty());
    }
}
