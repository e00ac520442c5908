//! `[ensemble]`: the number of replicas and the seed, in their rows' ranges (the seed's upper
//! end, 2^63 − 1, is TOML's: its integers are signed 64-bit).

use crate::error::ScenarioError;
use crate::read::Doc;

/// The replicas (≥ 1) and the seed (0 ..= 2^63 − 1).
pub(super) fn ensemble(doc: &Doc) -> Result<(u64, u64), ScenarioError> {
    let replicas = doc.require("ensemble", "replicas", doc.int("ensemble", "replicas")?)?;
    let replicas = super::int_in_range("ensemble", "replicas", replicas, None)?;
    let seed = doc.require("ensemble", "seed", doc.int("ensemble", "seed")?)?;
    let seed = super::int_in_range("ensemble", "seed", seed, None)?;
    Ok((replicas as u64, seed as u64))
}
