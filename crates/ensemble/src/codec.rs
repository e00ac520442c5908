//! An exact binary encoding of an [`Accumulator`], for checkpoints and shard partial states.
//!
//! Little-endian 64-bit words; floats as their bit patterns, so decoding gives back the
//! accumulator bit for bit and a resumed or merged run folds exactly as an uninterrupted one.

use crate::classes::ClassStats;
use crate::estimators::Estimators;
use crate::histogram::Histogram;
use crate::moments::Moments;
use crate::quantiles::{QuantileSketch, Tuple};
use crate::runner::Accumulator;
use std::fmt;

const MAGIC: u64 = 0x5048_4346_4143_0002; // "PHCFAC", version 2 (waves, collisions, quantiles)

/// The tag of the section of quantile sketches (after the estimators).
const QUANTILE_SECTION: u64 = 0x5148_4346_5153_0001; // "PHCFQS", version 1

/// The tag of the section of a fleet's class observables (after the quantile sketches; only
/// when there are any, so an accumulator without a fleet has the bytes it always had).
const CLASS_SECTION: u64 = 0x5048_4346_434C_0001; // "PHCFCL", version 1

/// A byte string that is not an encoded accumulator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CodecError(String);

impl fmt::Display for CodecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "not a phcf accumulator: {}", self.0)
    }
}

impl std::error::Error for CodecError {}

struct Writer(Vec<u8>);

impl Writer {
    fn u(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f(&mut self, x: f64) {
        self.u(x.to_bits());
    }
    fn moments(&mut self, m: &Moments) {
        self.u(m.count);
        [m.mean, m.m2, m.min, m.max].iter().for_each(|&x| self.f(x));
    }
    fn histogram(&mut self, h: &Histogram) {
        self.f(h.mean);
        self.f(h.sd);
        self.u(h.total);
        self.u(h.counts.len() as u64);
        h.counts.iter().for_each(|&c| self.u(c));
    }
    /// count, the tuples (value bits, g | Δ << 32), the pending values.
    fn sketch(&mut self, s: &QuantileSketch) {
        self.u(s.summarised());
        self.u(s.tuples().len() as u64);
        for t in s.tuples() {
            self.f(t.value());
            self.u(u64::from(t.g()) | (u64::from(t.delta()) << 32));
        }
        self.u(s.pending().len() as u64);
        s.pending().iter().for_each(|&x| self.f(x));
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn u(&mut self) -> Result<u64, CodecError> {
        let (head, rest) =
            self.0.split_first_chunk::<8>().ok_or_else(|| CodecError("truncated".into()))?;
        self.0 = rest;
        Ok(u64::from_le_bytes(*head))
    }
    fn f(&mut self) -> Result<f64, CodecError> {
        self.u().map(f64::from_bits)
    }
    fn len(&mut self, max: u64) -> Result<usize, CodecError> {
        let n = self.u()?;
        if n > max {
            return Err(CodecError(format!("length {n} > {max}")));
        }
        Ok(n as usize)
    }
    fn string(&mut self) -> Result<String, CodecError> {
        let n = self.len(1 << 16)?;
        let (head, rest) =
            self.0.split_at_checked(n).ok_or_else(|| CodecError("truncated".into()))?;
        self.0 = rest;
        String::from_utf8(head.to_vec()).map_err(|_| CodecError("a name not UTF-8".into()))
    }
    fn moments(&mut self) -> Result<Moments, CodecError> {
        Ok(Moments {
            count: self.u()?,
            mean: self.f()?,
            m2: self.f()?,
            min: self.f()?,
            max: self.f()?,
        })
    }
    fn histogram(&mut self) -> Result<Histogram, CodecError> {
        let (mean, sd, total) = (self.f()?, self.f()?, self.u()?);
        let n = self.len(1 << 20)?;
        let counts = (0..n).map(|_| self.u()).collect::<Result<_, _>>()?;
        Ok(Histogram { mean, sd, counts, total })
    }
    fn sketch(&mut self) -> Result<QuantileSketch, CodecError> {
        let count = self.u()?;
        let n = self.len(1 << 32)?;
        let tuples = (0..n)
            .map(|_| {
                let (value, gd) = (self.f()?, self.u()?);
                Ok(Tuple::new(value, gd as u32, (gd >> 32) as u32))
            })
            .collect::<Result<Vec<_>, CodecError>>()?;
        let n = self.len(1 << 32)?;
        let pending = (0..n).map(|_| self.f()).collect::<Result<_, _>>()?;
        QuantileSketch::from_parts(count, tuples, pending)
            .ok_or_else(|| CodecError("quantile sketch: tuples do not sum to its count".into()))
    }
}

/// The bytes of `acc`.
pub fn encode_accumulator(acc: &Accumulator) -> Vec<u8> {
    let mut w = Writer(Vec::new());
    w.u(MAGIC);
    w.u(acc.blocks.start);
    w.u(acc.blocks.end);
    w.u(acc.next);
    w.u(acc.timeseries.len() as u64);
    acc.timeseries.iter().for_each(|m| w.moments(m));
    let e = &acc.estimators;
    for m in [
        &e.window_mean_speed,
        &e.window_mean_speed_dev2,
        &e.window_speed_variance,
        &e.window_gap_variance,
        &e.log_v_slope,
        &e.final_dev2,
    ] {
        w.moments(m);
    }
    w.u(e.ks.len() as u64);
    let nonzero: Vec<(usize, u32)> =
        e.ks.iter().copied().enumerate().filter(|&(_, c)| c > 0).collect();
    w.u(nonzero.len() as u64);
    for (i, c) in nonzero {
        w.u(i as u64);
        w.u(u64::from(c));
    }
    for h in [&e.hist_mean_speed, &e.hist_deviation, &e.hist_gap] {
        w.histogram(h);
    }
    w.u(e.diverged);
    w.f(e.earliest_divergence);
    w.u(e.wave_speed.len() as u64);
    e.wave_speed.iter().chain(&e.wave_power).for_each(|m| w.moments(m));
    w.u(e.replicas);
    w.u(e.collisions);
    w.f(e.earliest_collision);
    w.u(e.collided);
    w.f(e.earliest_contact);
    w.u(QUANTILE_SECTION);
    w.u(acc.quantiles.len() as u64);
    acc.quantiles.iter().for_each(|s| w.sketch(s));
    let c = &acc.classes;
    if c.width() > 0 {
        w.u(CLASS_SECTION);
        w.u(c.width() as u64);
        for name in &c.names {
            w.u(name.len() as u64);
            w.0.extend_from_slice(name.as_bytes());
        }
        w.u(c.timeseries.len() as u64);
        c.timeseries.iter().chain(&c.limits).for_each(|m| w.moments(m));
        c.quantiles.iter().for_each(|s| w.sketch(s));
    }
    w.0
}

/// Decodes one accumulator from the front of `bytes`; returns it and the bytes after it.
pub fn decode_accumulator(bytes: &[u8]) -> Result<(Accumulator, &[u8]), CodecError> {
    let mut r = Reader(bytes);
    if r.u()? != MAGIC {
        return Err(CodecError("bad magic number or version".into()));
    }
    let (start, end, next) = (r.u()?, r.u()?, r.u()?);
    if !(start <= next && next <= end) {
        return Err(CodecError(format!("blocks {start}..{end} with next {next}")));
    }
    let n = r.len(1 << 27)?;
    let timeseries = (0..n).map(|_| r.moments()).collect::<Result<_, _>>()?;
    let mut m = || r.moments();
    let (a, b, c, d, e, f) = (m()?, m()?, m()?, m()?, m()?, m()?);
    let ks_len = r.len(1 << 24)?;
    let mut ks = vec![0u32; ks_len];
    let nonzero = r.len(ks_len as u64)?;
    for _ in 0..nonzero {
        let (i, count) = (r.u()? as usize, r.u()?);
        let slot = ks.get_mut(i).ok_or_else(|| CodecError(format!("KS bin {i}")))?;
        *slot = u32::try_from(count).map_err(|_| CodecError("KS count".into()))?;
    }
    let (h1, h2, h3) = (r.histogram()?, r.histogram()?, r.histogram()?);
    let (diverged, earliest_divergence) = (r.u()?, r.f()?);
    let modes = r.len(1 << 20)?;
    let wave_speed = (0..modes).map(|_| r.moments()).collect::<Result<_, _>>()?;
    let wave_power = (0..modes).map(|_| r.moments()).collect::<Result<_, _>>()?;
    let estimators = Estimators {
        window_mean_speed: a,
        window_mean_speed_dev2: b,
        window_speed_variance: c,
        window_gap_variance: d,
        log_v_slope: e,
        final_dev2: f,
        ks,
        hist_mean_speed: h1,
        hist_deviation: h2,
        hist_gap: h3,
        diverged,
        earliest_divergence,
        wave_speed,
        wave_power,
        replicas: r.u()?,
        collisions: r.u()?,
        earliest_collision: r.f()?,
        collided: r.u()?,
        earliest_contact: r.f()?,
    };
    if r.u()? != QUANTILE_SECTION {
        return Err(CodecError("no quantile section".into()));
    }
    let n = r.len(1 << 27)?;
    let quantiles = (0..n).map(|_| r.sketch()).collect::<Result<_, _>>()?;
    let mut classes = ClassStats::default();
    if r.0.get(..8).is_some_and(|w| w == CLASS_SECTION.to_le_bytes()) {
        r.u()?;
        let width = r.len(1 << 20)?;
        let names = (0..width).map(|_| r.string()).collect::<Result<Vec<_>, _>>()?;
        let n = r.len(1 << 27)?;
        let timeseries = (0..n).map(|_| r.moments()).collect::<Result<_, _>>()?;
        let limits = (0..width).map(|_| r.moments()).collect::<Result<_, _>>()?;
        let quantiles = (0..n).map(|_| r.sketch()).collect::<Result<_, _>>()?;
        classes = ClassStats { names, timeseries, quantiles, limits };
    }
    let acc = Accumulator { blocks: start..end, next, timeseries, estimators, quantiles, classes };
    Ok((acc, r.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimators::Predictions;
    use crate::runner::{Ensemble, simulate_block};
    use phcf_core::{Control, Model, Potential, TimeGrid};

    #[test]
    fn round_trip_is_exact_and_truncation_is_an_error() {
        // A weak barrier that the explicit step overshoots: collisions and contacts to carry.
        let model =
            Model::new(5, 30.0, 0.8, 0.5, 1.0, Control::open_loop(0.5, 1.0).unwrap()).unwrap();
        let model = model.with_potential(Potential::log_barrier(0.01, 5.0).unwrap()).unwrap();
        let grid = TimeGrid::new(0.01, 1.0, 0.1).unwrap();
        let ens = Ensemble::new(model, grid, 3, 100)
            .unwrap()
            .with_collision_gap(5.5)
            .with_stationary_from(0.5);
        let linear = ens.clone().with_model(model.linearised().unwrap());
        let p = Predictions::new(&linear);
        let (block, _) = simulate_block(&ens, &p, 1, &|_| {});
        let e = &block.estimators;
        assert!(e.collided > 0 && e.collisions > 0, "{} {}", e.collided, e.collisions);
        let mut bytes = encode_accumulator(&block);
        bytes.extend(encode_accumulator(&block));
        let (back, rest) = decode_accumulator(&bytes).unwrap();
        assert_eq!(back, block);
        let (again, rest) = decode_accumulator(rest).unwrap();
        assert!(rest.is_empty() && again == block);
        assert!(decode_accumulator(&bytes[..bytes.len() / 3]).is_err());
        // A fold of blocks: its quantile summaries (compressed tuples) come back exactly.
        let mut acc = Accumulator::new(&ens, &p, 0..2);
        acc.merge(&simulate_block(&ens, &p, 0, &|_| {}).0);
        acc.merge(&block);
        for chunk in 0..20 {
            let mut b = QuantileSketch::default();
            (0..64).for_each(|i| b.push(f64::from(i * 37 % 64 + chunk)));
            acc.quantiles[0].merge(&b);
        }
        assert!(acc.quantiles[0].tuples().iter().any(|t| t.g() > 1 && t.delta() > 0));
        let bytes = encode_accumulator(&acc);
        let (back, rest) = decode_accumulator(&bytes).unwrap();
        assert!(rest.is_empty() && back == acc);
        assert!(decode_accumulator(b"not an accumulator at all").is_err());
    }
}
