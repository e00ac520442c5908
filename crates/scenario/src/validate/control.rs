//! `[control]`: the kind, the closed loop's speed function and their keys. The rules between
//! keys: γ > 0 under a control (with a note when γ = 0: that is kind "none"), and γ absent or 0
//! under kind "none".

use phcf_core::{Control, ParamError, SpeedFunction};

use crate::error::{ErrorKind, ScenarioError};
use crate::keys;
use crate::read::Doc;
use crate::render::fmt_float;

/// The control of `[control]`: the kind (and the closed loop's function) decide which keys are
/// required; [`crate::kinds::check_kind`] has refused the keys of other kinds.
pub(super) fn control(doc: &Doc) -> Result<Control, ScenarioError> {
    let kind = doc.require("control", "kind", doc.string("control", "kind")?)?;
    let gamma = doc.real("control", "gamma")?;
    // γ = 0 with a control is the uncontrolled model under another name: say so.
    let hint = |e: ParamError| {
        let err = ScenarioError::from_param(e);
        if gamma == Some(0.0) {
            err.with_note(r#" (γ = 0 is control.kind = "none")"#)
        } else {
            err
        }
    };
    let req = |key: &str| doc.req_real("control", key);
    match kind {
        "open-loop" => {
            let g = doc.require("control", "gamma", gamma)?;
            Control::open_loop(g, req("speed")?).map_err(hint)
        }
        "closed-loop" => {
            let g = doc.require("control", "gamma", gamma)?;
            let function = match doc.string("control", "function")?.unwrap_or("linear") {
                "bando" => {
                    let width = doc.real("control", "width")?.unwrap_or(1.0);
                    SpeedFunction::bando(req("max_speed")?, req("critical_gap")?, width)
                }
                "saturated" => SpeedFunction::saturated(
                    req("time_gap")?,
                    req("vehicle_length")?,
                    req("max_speed")?,
                ),
                "tanh" => {
                    SpeedFunction::tanh(req("v1")?, req("v2")?, req("c1")?, req("c2")?, req("l_c")?)
                }
                "cosine" => SpeedFunction::cosine(req("max_speed")?, req("h_st")?, req("h_go")?),
                _ => {
                    let (t, l) = (req("time_gap")?, req("vehicle_length")?);
                    return Control::closed_loop(g, t, l).map_err(hint);
                }
            };
            Control::feedback(g, function.map_err(ScenarioError::from_param)?).map_err(hint)
        }
        // "none" (check_kind has refused any other name).
        _ => uncontrolled(gamma),
    }
}

/// Kind "none": γ absent or 0; a γ > 0 needs a control kind.
fn uncontrolled(gamma: Option<f64>) -> Result<Control, ScenarioError> {
    match gamma {
        None | Some(0.0) => Ok(Control::None),
        Some(g) => {
            let (err_kind, why) = if g.is_finite() && g > 0.0 {
                (
                    ErrorKind::Conflict,
                    r#"; γ > 0 needs a control kind, "open-loop" or "closed-loop""#,
                )
            } else if g.is_finite() {
                (ErrorKind::OutOfRange, "")
            } else {
                (ErrorKind::NotFinite, "")
            };
            let allowed = format!(r#"absent or 0 for control.kind = "none"{why}"#);
            let param = keys::the("control", "gamma").param();
            Err(ScenarioError::range(err_kind, &param, fmt_float(g), allowed))
        }
    }
}
