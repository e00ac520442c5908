//! Figure 1, `spacetime`: the upper panels of the seed's figures, the trajectories of one
//! replica on the ring (position qₙ mod L against t), coloured by speed, with a colour bar.

use crate::data::Trajectories;
use crate::folder::Run;
use crate::save::Draw;
use crate::style::{
    Area, DrawResult, LABEL, TICK, Tx, class_colour, quantile, speed_colour, tick, titled,
};
use plotters::prelude::*;

/// The trajectory of one vehicle as polylines of one colour level each: every `stride` records
/// a segment coloured by the level of the mean recorded speed along it, joined to the previous
/// one when the level is the same. A jump of more than `wrap` between records is a lap of the
/// ring, not a move, and breaks the line, as do non-finite values.
fn polylines(
    v: &[(f64, f64, f64)],
    stride: usize,
    wrap: f64,
    level: impl Fn(f64) -> usize,
) -> Vec<(usize, Vec<(f64, f64)>)> {
    let finite = |r: &(f64, f64, f64)| r.0.is_finite() && r.1.is_finite() && r.2.is_finite();
    let breaks =
        |k: usize| !(finite(&v[k]) && finite(&v[k + 1])) || (v[k + 1].1 - v[k].1).abs() >= wrap;
    let mut lines: Vec<(usize, Vec<(f64, f64)>)> = Vec::new();
    let mut i = 0;
    while i + 1 < v.len() {
        let j = (i + stride).min(v.len() - 1);
        let cut = (i..j).find(|&k| breaks(k));
        let end = cut.unwrap_or(j);
        if end > i {
            let mean = v[i..=end].iter().map(|r| r.2).sum::<f64>() / (end - i + 1) as f64;
            let (k, start, stop) = (level(mean), (v[i].0, v[i].1), (v[end].0, v[end].1));
            match lines.last_mut() {
                Some((last, pts)) if *last == k && pts.last() == Some(&start) => pts.push(stop),
                _ => lines.push((k, vec![start, stop])),
            }
        }
        i = if cut.is_some() { end + 1 } else { j };
    }
    lines
}

/// Figure 1: the upper panels of the seed's figures.
pub(crate) struct SpaceTime<'a> {
    pub(crate) run: &'a Run,
    pub(crate) tr: &'a Trajectories,
}

impl Draw for SpaceTime<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (run, tr) = (self.run, self.tr);
        let s = &run.scenario;
        let length = s.model.length();
        let horizon = s.grid.horizon();
        let body = titled(
            root,
            tx,
            &format!("Trajectories of replica {} on the ring: {}", tr.replica, run.regime()),
            &run.parameters(),
        )?;
        let (plot, bar) = body.split_horizontally(body.dim_in_pixel().0 - 110);
        let mut speeds: Vec<f64> = tr.vehicles.iter().flatten().map(|r| r.2).collect();
        let (lo, hi) = (quantile(&mut speeds, 0.005), quantile(&mut speeds, 0.995));
        let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 0.5, lo + 0.5) };
        // 24 levels of colour: a discrete scale reads as well and compresses three times better.
        const LEVELS: usize = 24;
        let level =
            |v: f64| (((v - lo) / (hi - lo) * LEVELS as f64).max(0.0) as usize).min(LEVELS - 1);
        let shade = |k: usize| speed_colour(k as f64 / (LEVELS - 1) as f64);

        let mut chart = ChartBuilder::on(&plot)
            .margin(10)
            .margin_right(20)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(0.0..horizon, 0.0..length)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(tx.s("time t (model time units)"))
            .y_desc(tx.s("position qₙ mod L (model length units)"))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style(LABEL)
            .label_style(TICK)
            .draw()?;
        // About one segment per two pixel columns and vehicle.
        let records = tr.vehicles[0].len().max(2);
        let stride = records.div_ceil(550).max(1);
        let wrap = 0.5 * length;
        // A mixed fleet: the vehicles of every class but the first drawn over a wider line of
        // their class's colour (named in the legend at the top), the speed colour inside.
        let fleet = s.fleet.as_ref().filter(|f| f.classes().len() > 1);
        for (n, v) in tr.vehicles.iter().enumerate() {
            let lines = polylines(v, stride, wrap, level);
            let class = fleet.and_then(|f| f.vehicles().get(n)).map_or(0, |x| x.class);
            if class > 0 {
                let under = class_colour(class).stroke_width(6);
                chart.draw_series(
                    lines.iter().map(|(_, pts)| PathElement::new(pts.clone(), under)),
                )?;
            }
            chart.draw_series(
                lines.into_iter().map(|(k, pts)| PathElement::new(pts, shade(k).stroke_width(2))),
            )?;
        }
        if let Some(f) = fleet {
            let names = f.classes().iter().enumerate().skip(1);
            let entries: Vec<(String, RGBColor)> = names
                .filter(|(c, _)| f.members(*c).next().is_some())
                .map(|(c, name)| (format!("class {name}"), class_colour(c)))
                .collect();
            for (i, (name, colour)) in entries.iter().enumerate() {
                let (x, y) = (horizon * (0.02 + 0.2 * i as f64), length * 0.98);
                let mark =
                    PathElement::new(vec![(x, y), (x + horizon * 0.03, y)], colour.stroke_width(6));
                chart.draw_series(std::iter::once(mark))?;
                let text = Text::new(name.clone(), (x + horizon * 0.04, y), TICK.into_font());
                chart.draw_series(std::iter::once(text))?;
            }
        }

        // The colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(10)
            .margin_bottom(55)
            .margin_right(12)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(tx.s("speed pₙ"))
            .y_label_formatter(&tick)
            .axis_desc_style(LABEL)
            .label_style(TICK)
            .draw()?;
        let step = (hi - lo) / LEVELS as f64;
        cb.draw_series((0..LEVELS).map(|k| {
            let a = lo + step * k as f64;
            Rectangle::new([(0.0, a), (1.0, a + step)], shade(k).filled())
        }))?;
        Ok(())
    }
}
