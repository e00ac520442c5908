//! `[road]`: the number of vehicles N and the length L (their ranges in the key table; L's and
//! N's are checked again by [`phcf_core::Model::new`] with the same words).

use crate::error::ScenarioError;
use crate::read::Doc;

/// N as given (an integer, not yet in range) and L.
pub(super) fn road(doc: &Doc) -> Result<(i64, f64), ScenarioError> {
    let vehicles = doc.require("road", "vehicles", doc.int("road", "vehicles")?)?;
    let length = doc.req_real("road", "length")?;
    Ok((vehicles, length))
}

/// N in its range (≥ 2).
pub(super) fn vehicles(n: i64) -> Result<usize, ScenarioError> {
    let n = super::int_in_range("road", "vehicles", n, None)?;
    Ok(usize::try_from(n).expect("N >= 2 fits a usize"))
}
