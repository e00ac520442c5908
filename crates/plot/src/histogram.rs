//! Figure 3, `histogram`: the limit laws at the horizon, the histograms of p̄, pₙ − p̄ and Δqₙ
//! against their Gaussian laws under the scheme.

use crate::data::Histograms;
use crate::folder::{Run, round};
use crate::save::Draw;
use crate::style::{Area, BAND, DrawResult, FONT, LABEL, THEORY, TICK, Tx, range, tick, titled};
use phcf_theory::Transient;
use plotters::prelude::*;

/// Figure 3: the limit laws at the horizon.
pub(crate) struct LimitLaws<'a> {
    pub(crate) run: &'a Run,
    pub(crate) h: &'a Histograms,
    pub(crate) theory: &'a Transient,
}

impl Draw for LimitLaws<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, th) = (self.run, self.theory);
        let m = &run.scenario.model;
        let horizon = run.scenario.grid.horizon();
        let body = titled(
            root,
            tx,
            &format!(
                "Distributions at the horizon t = {horizon} and their Gaussian laws: {}",
                run.regime()
            ),
            &run.parameters(),
        )?;
        let last = th.times.len().saturating_sub(1);
        let at = |v: &[f64]| v.get(last).copied().unwrap_or(f64::NAN);
        let ks = self.h.ks.map_or(String::new(), |(d, c)| {
            format!(": KS distance {d:.3} (1 % critical value {c:.3})")
        });
        let panels = [
            (
                "mean_speed",
                format!("mean speed p̄{ks}"),
                "p̄",
                at(&th.mean_speed),
                at(&th.mean_speed_variance),
            ),
            (
                "speed_deviation",
                "speed deviations pₙ − p̄, all vehicles".to_string(),
                "pₙ − p̄",
                0.0,
                at(&th.relative_speed_variance),
            ),
            (
                "gap",
                "gaps Δqₙ, all vehicles".to_string(),
                "Δqₙ",
                m.mean_gap(),
                at(&th.vehicle_gap_variance),
            ),
        ];
        let areas = body.split_evenly((1, panels.len()));
        for ((obs, title, x_desc, mean, var), area) in panels.iter().zip(&areas) {
            let Some(h) = self.h.by_observable.get(*obs) else { continue };
            let sd = var.sqrt();
            let filled: Vec<&(f64, f64, f64)> = h.bins.iter().filter(|b| b.2 > 0.0).collect();
            let (xlo, xhi) = if sd.is_finite() && sd > 0.0 {
                let (lo, hi) = range(filled.iter().flat_map(|b| [b.0, b.1]));
                (lo.min(mean - 4.0 * sd), hi.max(mean + 4.0 * sd))
            } else {
                range(h.bins.iter().flat_map(|b| [b.0, b.1]))
            };
            // The Gaussian density N(m, s²) of the scheme at the horizon (phcf-theory).
            let pdf = |x: f64| {
                let z = (x - mean) / sd;
                (-0.5 * z * z).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt())
            };
            let curve: Vec<(f64, f64)> = (0..=400)
                .map(|k| xlo + (xhi - xlo) * f64::from(k) / 400.0)
                .map(|x| (x, pdf(x)))
                .filter(|p| p.1.is_finite())
                .collect();
            let ytop = h
                .bins
                .iter()
                .map(|b| b.2)
                .chain(curve.iter().map(|p| p.1))
                .filter(|y| y.is_finite())
                .fold(0.0, f64::max);
            let ytop = if ytop > 0.0 { 1.25 * ytop } else { 1.0 };
            let mut chart = ChartBuilder::on(area)
                .caption(tx.s(title), TICK)
                .margin(10)
                .margin_right(18)
                .x_label_area_size(45)
                .y_label_area_size(65)
                .build_cartesian_2d(xlo..xhi, 0.0..ytop)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(tx.s(x_desc))
                .y_desc("probability density")
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .axis_desc_style(LABEL)
                .label_style(TICK)
                .draw()?;
            chart
                .draw_series(
                    h.bins
                        .iter()
                        .filter(|b| b.2.is_finite())
                        .map(|b| Rectangle::new([(b.0, 0.0), (b.1, b.2)], BAND.mix(0.6).filled())),
                )?
                .label(format!("histogram, {} values", h.count))
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], BAND.mix(0.6).filled())
                });
            chart
                .draw_series(std::iter::once(PathElement::new(curve, THEORY.stroke_width(2))))?
                .label(format!("theory N({}, {}²)", round(*mean, 4), round(sd, 4)))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], THEORY.stroke_width(2))
                });
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font(TICK)
                .draw()?;
        }
        let (w, h) = root.dim_in_pixel();
        root.draw(&Text::new(
            format!("phcf {}", run.version()),
            (w as i32 - 80, h as i32 - 18),
            (FONT, 12).into_font().color(&BLACK.mix(0.4)),
        ))?;
        Ok(())
    }
}
