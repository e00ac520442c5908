//! The scenario arguments of every command that loads a scenario (`run`, `theory`,
//! `convergence`; flatten [`ScenarioArgs`] into a new command): the file, `--set` and `--unset`.

use crate::fail::{Fail, bad_input};
use phcf_scenario::{Overrides, Scenario};
use std::path::{Path, PathBuf};

/// A scenario file and its overrides.
#[derive(clap::Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    #[command(flatten)]
    pub overrides: OverrideArgs,
}

/// The overrides of a scenario file (README "Overrides").
#[derive(clap::Args, Debug, Clone, Default)]
pub struct OverrideArgs {
    /// Override any scenario key, `table.key=value` (repeatable, applied in order). A change of
    /// kind (control.kind, control.function, model.potential, time.scheme) drops the file's
    /// keys that only the old kind takes, with a warning.
    #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
    pub sets: Vec<String>,
    /// Remove a key of the scenario file before validation (repeatable).
    #[arg(long = "unset", value_name = "TABLE.KEY")]
    pub unsets: Vec<String>,
}

impl OverrideArgs {
    /// Loads the scenario at `path` with these overrides and the `extra` sets after them (from
    /// flags such as `--replicas`), printing the warnings on stderr (one line each).
    pub fn load(&self, path: &Path, extra: &[String]) -> Result<Scenario, Fail> {
        let overrides = Overrides {
            sets: self.sets.iter().chain(extra).cloned().collect(),
            unsets: self.unsets.clone(),
        };
        let loaded =
            phcf_scenario::load_with(path, &overrides).map_err(|e| bad_input(e.to_string()))?;
        for w in &loaded.warnings {
            eprintln!("warning: {w}");
        }
        Ok(loaded.scenario)
    }
}

impl ScenarioArgs {
    /// Loads the scenario with its overrides and the `extra` sets after them.
    pub fn load(&self, extra: &[String]) -> Result<Scenario, Fail> {
        self.overrides.load(&self.scenario, extra)
    }
}
