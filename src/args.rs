//! The flags of every command that runs replicas, declared once: `--seed`, `--out`,
//! `--threads` ([`CommonArgs`]) and `--replicas` ([`EnsembleArgs`]). A command whose help for
//! one of them differs says so with `#[command(mut_arg("out", |a| a.help("…")))]`.

use crate::fail::{Fail, bad_input};
use std::path::PathBuf;
use std::time::Duration;

/// `--seed`, `--out`, `--threads`.
#[derive(clap::Args, Debug, Clone, Default)]
pub(crate) struct CommonArgs {
    /// Override `ensemble.seed`.
    #[arg(long)]
    pub(crate) seed: Option<u64>,
    /// The output folder (default `runs/<name>`).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
}

impl CommonArgs {
    /// The worker threads: `--threads` (≥ 1), or all cores.
    pub(crate) fn threads(&self) -> Result<usize, Fail> {
        match self.threads {
            Some(0) => Err(bad_input("--threads 0: must be >= 1")),
            Some(t) => Ok(t),
            None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
        }
    }

    /// `--seed` as a `--set`.
    pub(crate) fn seed_set(&self) -> Option<String> {
        self.seed.map(|s| format!("ensemble.seed={s}"))
    }
}

/// `--replicas` and the [`CommonArgs`].
#[derive(clap::Args, Debug, Clone, Default)]
pub(crate) struct EnsembleArgs {
    /// Override `ensemble.replicas`.
    #[arg(long)]
    pub(crate) replicas: Option<u64>,
    #[command(flatten)]
    pub(crate) common: CommonArgs,
}

impl EnsembleArgs {
    /// `--replicas` and `--seed` as `--set`s, in that order.
    pub(crate) fn sets(&self) -> Vec<String> {
        let replicas = self.replicas.map(|r| format!("ensemble.replicas={r}"));
        replicas.into_iter().chain(self.common.seed_set()).collect()
    }
}

/// `--checkpoint-every SECONDS` (of `run` and `sweep`) as a duration: a number of seconds > 0.
pub(crate) fn checkpoint_every(seconds: f64) -> Result<Duration, Fail> {
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(bad_input(format!(
            "--checkpoint-every {seconds}: must be a number of seconds > 0"
        )));
    }
    Ok(Duration::from_secs_f64(seconds))
}
