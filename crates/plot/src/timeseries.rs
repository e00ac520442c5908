//! Figure 2, `timeseries`: the lower panels of the seed's figures, the mean speed p̄(t), the
//! speed variance V(t) and the speed of vehicle 1 of one replica, beside the ensemble mean and
//! its quantile bands across replicas (mean ± 2 sd in folders without quantiles) and the exact
//! moments of the scheme.

use crate::data::Series;
use crate::folder::Run;
use crate::save::Draw;
use crate::style::{
    Area, BAND, Curve, DrawResult, ENSEMBLE, LABEL, REPLICA, Swatch, THEORY, TICK, Tx,
    class_colour, legend_row, pieces, range, tick, titled,
};
use phcf_theory::Transient;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// Figure 2: the lower panels of the seed's figures.
pub(crate) struct TimeSeries<'a> {
    pub(crate) run: &'a Run,
    pub(crate) s: &'a Series,
    pub(crate) theory: &'a Transient,
}

/// One panel of the time-series figure.
struct Panel<'a> {
    title: &'a str,
    y_desc: &'a str,
    observable: &'a str,
    replica: &'a [f64],
    theory_mean: &'a [f64],
    /// Var of the observable under the scheme, for a ± 2 sd band, where it is known.
    theory_variance: Option<&'a [f64]>,
}

impl Draw for TimeSeries<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, s, th) = (self.run, self.s, self.theory);
        let body = titled(
            root,
            tx,
            &format!("Replica {}, the ensemble and the theory: {}", s.replica, run.regime()),
            &run.parameters(),
        )?;
        let (strip, body) = body.split_vertically(30);
        let replicas = run.scenario.replicas;
        let mut legend = if run.has_quantiles() {
            vec![
                (Swatch::Band(BAND.mix(0.25)), format!("5–95 % of {replicas} replicas")),
                (Swatch::Band(BAND.mix(0.6)), "25–75 %".to_string()),
            ]
        } else {
            vec![(
                Swatch::Band(BAND.mix(0.35)),
                format!("ensemble mean ± 2 sd across {replicas} replicas"),
            )]
        };
        legend.extend([
            (Swatch::Line(ENSEMBLE, 1), "ensemble mean".to_string()),
            (Swatch::Line(REPLICA, 2), format!("replica {}", s.replica)),
            (Swatch::Dashed(THEORY, 2, 8, 5), "theory: expectation under the scheme".into()),
            (Swatch::Dashed(THEORY, 1, 2, 4), "theory: expectation ± 2 sd".into()),
        ]);
        for (c, name) in self.classes() {
            let label = format!("class {name}: 25–75 % and mean");
            legend.push((Swatch::Band(class_colour(c).mix(0.35)), label));
        }
        legend_row(&strip, tx, &legend)?;
        let panels = [
            Panel {
                title: "mean speed p̄(t) = (1/N) Σ pₙ",
                y_desc: "p̄",
                observable: "mean_speed",
                replica: &s.mean_speed,
                theory_mean: &th.mean_speed,
                theory_variance: Some(&th.mean_speed_variance),
            },
            Panel {
                title: "speed variance V(t) = (1/(N − 1)) Σ (pₙ − p̄)²",
                y_desc: "V",
                observable: "speed_variance",
                replica: &s.speed_variance,
                theory_mean: &th.speed_variance,
                theory_variance: None,
            },
            Panel {
                title: "speed of vehicle 1, p₁(t)",
                y_desc: "p₁",
                observable: "vehicle_speed",
                replica: &s.vehicle_speed,
                theory_mean: &th.mean_speed,
                theory_variance: Some(&th.vehicle_speed_variance),
            },
        ];
        let areas = body.split_evenly((panels.len(), 1));
        for (p, area) in panels.iter().zip(&areas) {
            self.panel(area, tx, p)?;
        }
        Ok(())
    }
}

impl TimeSeries<'_> {
    /// The classes of a mixed fleet with more than one vehicle (index, name): their bands are
    /// drawn in the panels of the mean speed and the speed variance.
    fn classes(&self) -> Vec<(usize, String)> {
        let Some(f) = &self.run.scenario.fleet else { return Vec::new() };
        if f.classes().len() < 2 {
            return Vec::new();
        }
        let many = |c: &usize| f.members(*c).nth(1).is_some();
        f.classes().iter().cloned().enumerate().filter(|(c, _)| many(c)).collect()
    }

    /// The 25–75 % band (mean ± sd without quantiles) and the mean of `observable` of each
    /// class of [`TimeSeries::classes`], in its colour.
    fn class_bands<DB: DrawingBackend, X, Y>(
        &self,
        chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
        observable: &str,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
        X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
        Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    {
        for (c, name) in self.classes() {
            let rows = self.run.ensemble(&format!("{observable}[{name}]"));
            if rows.is_empty() {
                continue;
            }
            let sd = |v: f64| if v.is_finite() && v >= 0.0 { v.sqrt() } else { f64::NAN };
            let bound = |k: usize, sign: f64| -> Vec<(f64, f64)> {
                let y = |r: &crate::folder::EnsembleRow| match r.quantiles {
                    Some(q) => q[k],
                    None => r.mean + sign * sd(r.variance),
                };
                rows.iter().map(|r| (r.t, y(r))).collect()
            };
            let (lo, hi) = (bound(1, -1.0), bound(3, 1.0));
            if lo.iter().chain(&hi).all(|r| r.0.is_finite() && r.1.is_finite()) {
                let poly: Vec<(f64, f64)> = lo.into_iter().chain(hi.into_iter().rev()).collect();
                let fill = class_colour(c).mix(0.3).filled();
                chart.draw_series(std::iter::once(Polygon::new(poly, fill)))?;
            }
            let t: Vec<f64> = rows.iter().map(|r| r.t).collect();
            let m: Vec<f64> = rows.iter().map(|r| r.mean).collect();
            let style = class_colour(c).stroke_width(1);
            chart
                .draw_series(pieces(&t, &m).into_iter().map(|pts| PathElement::new(pts, style)))?;
        }
        Ok(())
    }

    fn panel<DB: DrawingBackend>(&self, area: &Area<DB>, tx: Tx, p: &Panel) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, s, th) = (self.run, self.s, self.theory);
        let horizon = run.scenario.grid.horizon();
        let ens = run.ensemble(p.observable);
        let sd = |v: f64| if v.is_finite() && v >= 0.0 { v.sqrt() } else { f64::NAN };
        // The bands of the ensemble, (lower, upper, opacity), widest first: the 5–95 % and
        // 25–75 % quantiles across replicas, or mean ± 2 sd in folders without quantiles.
        let bands: Vec<(Curve, Curve, f64)> = if run.has_quantiles() {
            let q = |k: usize| -> Vec<(f64, f64)> {
                ens.iter().map(|r| (r.t, r.quantiles.map_or(f64::NAN, |q| q[k]))).collect()
            };
            vec![(q(0), q(4), 0.25), (q(1), q(3), 0.45)]
        } else {
            let lo = ens.iter().map(|r| (r.t, r.mean - 2.0 * sd(r.variance))).collect();
            let hi = ens.iter().map(|r| (r.t, r.mean + 2.0 * sd(r.variance))).collect();
            vec![(lo, hi, 0.35)]
        };
        let theory_band: Option<(Vec<f64>, Vec<f64>)> = p.theory_variance.map(|var| {
            let up = p.theory_mean.iter().zip(var).map(|(m, v)| m + 2.0 * sd(*v)).collect();
            let down = p.theory_mean.iter().zip(var).map(|(m, v)| m - 2.0 * sd(*v)).collect();
            (up, down)
        });
        let mut all: Vec<f64> = p.replica.to_vec();
        if p.observable != "vehicle_speed" {
            for (_, name) in self.classes() {
                let rows = run.ensemble(&format!("{}[{name}]", p.observable));
                all.extend(rows.iter().filter_map(|r| r.quantiles.map(|q| [q[1], q[3]])).flatten());
                all.extend(rows.iter().map(|r| r.mean));
            }
        }
        for (lo, hi, _) in &bands {
            all.extend(lo.iter().chain(hi).map(|r| r.1));
        }
        all.extend(p.theory_mean);
        if let Some((up, down)) = &theory_band {
            all.extend(up.iter().chain(down));
        }
        let (ylo, yhi) = range(all.into_iter());

        let mut chart = ChartBuilder::on(area)
            .caption(tx.s(p.title), LABEL)
            .margin(8)
            .margin_right(20)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..horizon, ylo..yhi)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .x_desc(tx.s("time t (model time units)"))
            .y_desc(tx.s(p.y_desc))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style(LABEL)
            .label_style(TICK)
            .draw()?;

        // The bands of the ensemble (none where a bound is NaN: mean ± 2 sd with fewer than two
        // replicas counting, or no replica left).
        let finite = |r: &(f64, f64)| r.0.is_finite() && r.1.is_finite();
        for (lo, hi, opacity) in &bands {
            if !lo.is_empty() && lo.iter().chain(hi).all(finite) {
                let poly: Vec<(f64, f64)> =
                    lo.iter().copied().chain(hi.iter().rev().copied()).collect();
                let fill = BAND.mix(*opacity).filled();
                chart.draw_series(std::iter::once(Polygon::new(poly, fill)))?;
            }
        }
        if p.observable != "vehicle_speed" {
            self.class_bands(&mut chart, p.observable)?;
        }
        let line = |t: &[f64], y: &[f64], style: ShapeStyle| {
            pieces(t, y)
                .into_iter()
                .map(move |pts| PathElement::new(pts, style))
                .collect::<Vec<_>>()
        };
        let dashed = |y: &[f64], dash: i32, space: i32, width: u32| {
            pieces(&th.times, y)
                .into_iter()
                .map(|pts| DashedPathElement::new(pts, dash, space, THEORY.stroke_width(width)))
                .collect::<Vec<_>>()
        };
        let ens_t: Vec<f64> = ens.iter().map(|r| r.t).collect();
        let ens_m: Vec<f64> = ens.iter().map(|r| r.mean).collect();
        chart.draw_series(line(&s.t, p.replica, REPLICA.stroke_width(1)))?;
        chart.draw_series(line(&ens_t, &ens_m, ENSEMBLE.stroke_width(1)))?;
        if let Some((up, down)) = &theory_band {
            chart.draw_series(dashed(down, 2, 4, 1))?;
            chart.draw_series(dashed(up, 2, 4, 1))?;
        }
        chart.draw_series(dashed(p.theory_mean, 8, 5, 2))?;
        Ok(())
    }
}
