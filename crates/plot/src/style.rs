//! What every figure shares: the embedded font, the fonts' sizes and the colours, tick labels,
//! the title lines, a legend row, the colour maps, and the small helpers on curves.

use crate::error::{ErrorKind, PlotError};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::error::Error;

/// The result of drawing on a plotters backend.
pub(crate) type DrawResult = Result<(), Box<dyn Error>>;

/// A curve of (t, y) points.
pub(crate) type Curve = Vec<(f64, f64)>;

/// DejaVu Sans, embedded: the figures render the same on any machine, with or without fonts.
pub(crate) fn register_fonts() -> Result<(), PlotError> {
    let bad = |_| {
        PlotError::new(ErrorKind::Font, "phcf plot: the embedded DejaVu Sans font does not load")
    };
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(bad)?;
    plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
        .map_err(bad)?;
    Ok(())
}

/// A drawing area of one figure.
pub(crate) type Area<DB> = DrawingArea<DB, Shift>;

/// Text for one backend. plotters' bitmap text places every glyph at the left edge of its
/// bounding box, so a combining mark (the macron of p̄) lands after its base letter; for the
/// bitmap the mark is put first, where it is drawn over the letter. SVG text is left as is.
#[derive(Clone, Copy)]
pub(crate) struct Tx {
    pub(crate) bitmap: bool,
}

impl Tx {
    pub(crate) fn s(self, text: &str) -> String {
        if !self.bitmap {
            return text.to_string();
        }
        let mut out: Vec<char> = Vec::with_capacity(text.len());
        for c in text.chars() {
            match out.last() {
                Some(&base) if ('\u{300}'..='\u{36f}').contains(&c) => {
                    out.pop();
                    out.push(c);
                    out.push(base);
                }
                _ => out.push(c),
            }
        }
        out.into_iter().collect()
    }
}

pub(crate) const FONT: &str = "sans-serif";
pub(crate) const TITLE: (&str, u32) = (FONT, 22);
pub(crate) const SUBTITLE: (&str, u32) = (FONT, 16);
pub(crate) const LABEL: (&str, u32) = (FONT, 16);
pub(crate) const TICK: (&str, u32) = (FONT, 14);
/// One replica's curves; the sweep's estimates.
pub(crate) const REPLICA: RGBColor = RGBColor(31, 90, 180);
pub(crate) const ENSEMBLE: RGBColor = RGBColor(20, 20, 20);
pub(crate) const BAND: RGBColor = RGBColor(120, 150, 200);
/// The classes of a mixed fleet, in the order of `[[fleet]]` (the first drawn plain).
pub(crate) const CLASSES: [RGBColor; 6] = [
    RGBColor(90, 90, 90),
    RGBColor(230, 120, 0),
    RGBColor(0, 150, 110),
    RGBColor(170, 40, 160),
    RGBColor(200, 170, 0),
    RGBColor(0, 120, 200),
];

/// The colour of class `c`.
pub(crate) fn class_colour(c: usize) -> RGBColor {
    CLASSES[c % CLASSES.len()]
}
/// Every theory curve.
pub(crate) const THEORY: RGBColor = RGBColor(210, 30, 30);
/// The exact stability boundary.
pub(crate) const BOUNDARY: RGBColor = RGBColor(0, 0, 0);
/// The seed's sufficient stability boundary.
pub(crate) const SUFFICIENT: RGBColor = RGBColor(90, 90, 90);

/// A tick label: at most 4 decimals, no trailing zeros.
pub(crate) fn tick(v: &f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

/// A tick label in scientific notation, 3 significant digits (0 as `0`).
pub(crate) fn sci(v: &f64) -> String {
    if *v == 0.0 { "0".into() } else { format!("{v:.2e}") }
}

/// Two title lines at the top of `root`; returns the area below them.
pub(crate) fn titled<DB: DrawingBackend>(
    root: &Area<DB>,
    tx: Tx,
    line1: &str,
    line2: &str,
) -> Result<Area<DB>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let (top, rest) = root.split_vertically(64);
    let w = top.dim_in_pixel().0 as i32;
    let centred = |(family, size): (&'static str, u32)| {
        TextStyle::from((family, size).into_font()).pos(Pos::new(HPos::Center, VPos::Top))
    };
    top.draw(&Text::new(tx.s(line1), (w / 2, 8), centred(TITLE)))?;
    top.draw(&Text::new(tx.s(line2), (w / 2, 39), centred(SUBTITLE)))?;
    Ok(rest)
}

/// How a legend entry is drawn.
pub(crate) enum Swatch {
    /// A filled rectangle.
    Band(RGBAColor),
    /// A line of a colour and width.
    Line(RGBColor, u32),
    /// A dashed line: colour, width, dash and space.
    Dashed(RGBColor, u32, i32, i32),
    /// A black cross (a cell that contradicts the theory).
    Cross,
    /// A black ring (the scenario's point).
    Ring,
    /// A filled dot of a colour (an estimate).
    Dot(RGBColor),
}

/// A one-row legend centred in `area`.
pub(crate) fn legend_row<DB: DrawingBackend>(
    area: &Area<DB>,
    tx: Tx,
    entries: &[(Swatch, String)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let style = TextStyle::from(TICK.into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let (gap, swatch) = (28, 26);
    let widths: Vec<i32> = entries
        .iter()
        .map(|(_, t)| area.estimate_text_size(&tx.s(t), &style).map_or(100, |(w, _)| w as i32))
        .collect();
    let total: i32 =
        widths.iter().map(|w| w + swatch + 6).sum::<i32>() + gap * (entries.len() as i32 - 1);
    let (w, h) = area.dim_in_pixel();
    let (mut x, y) = (((w as i32) - total).max(0) / 2, h as i32 / 2);
    for ((sw, text), tw) in entries.iter().zip(widths) {
        match sw {
            Swatch::Band(c) => {
                area.draw(&Rectangle::new([(x, y - 6), (x + swatch, y + 6)], c.filled()))?
            }
            Swatch::Line(c, width) => {
                area.draw(&PathElement::new(vec![(x, y), (x + swatch, y)], c.stroke_width(*width)))?
            }
            Swatch::Dashed(c, width, dash, space) => area.draw(&DashedPathElement::new(
                vec![(x, y), (x + swatch, y)],
                *dash,
                *space,
                c.stroke_width(*width),
            ))?,
            Swatch::Cross => area.draw(&Cross::new((x + 13, y), 6, BLACK.stroke_width(2)))?,
            Swatch::Ring => area.draw(&Circle::new((x + 13, y), 7, BLACK.stroke_width(2)))?,
            Swatch::Dot(c) => area.draw(&Circle::new((x + 13, y), 4, c.filled()))?,
        }
        area.draw(&Text::new(tx.s(text), (x + swatch + 6, y), style.clone()))?;
        x += swatch + 6 + tw + gap;
    }
    Ok(())
}

/// Splits a series at non-finite values into drawable pieces.
pub(crate) fn pieces(t: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for (&t, &y) in t.iter().zip(y) {
        if t.is_finite() && y.is_finite() {
            out.last_mut().expect("non-empty").push((t, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|p| !p.is_empty());
    out
}

/// The range [lo, hi] of the finite values, widened by 5 % (and never empty).
pub(crate) fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1.0) };
    (lo - pad, hi + pad)
}

/// The q-quantile of the finite values (nearest rank).
pub(crate) fn quantile(values: &mut Vec<f64>, q: f64) -> f64 {
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * q).round() as usize]
}

/// The speed colour map: red (slow) through orange, yellow and green to blue (fast).
pub(crate) fn speed_colour(x: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 7] = [
        (165, 0, 38),
        (230, 85, 30),
        (240, 170, 30),
        (170, 200, 60),
        (50, 160, 110),
        (40, 110, 185),
        (45, 35, 140),
    ];
    let x = if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 };
    let s = x * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The diverging colour map: blue (< 0), white (0), red (> 0), for `v` in −1 ..= 1; grey for
/// a non-finite `v`.
pub(crate) fn diverging(v: f64) -> RGBColor {
    if !v.is_finite() {
        return RGBColor(190, 190, 190);
    }
    let v = v.clamp(-1.0, 1.0);
    let (end, t) = if v < 0.0 { ((33, 102, 172), -v) } else { ((178, 24, 43), v) };
    let mix = |a: u8| (255.0 + (f64::from(a) - 255.0) * t).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}
