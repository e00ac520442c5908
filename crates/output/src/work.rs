//! The work folder of a run in progress, `DIR/.phcf-work/`: the resolved scenario and options,
//! the checkpoint, the rows and block states written so far. Every file in it is written
//! atomically, so a run killed at any moment leaves a consistent folder to resume from; the
//! results are moved into `DIR` only when the run is complete.
//!
//! Also the checks of an output folder before any work ([`output_folder`]), the moves of
//! the finished files into it ([`publish`]), and the one checkpoint saver of runs and sweep
//! cells ([`Saver`]).

use crate::error::OutputError;
use crate::row_files::{self, TrajectoryParts};
use crate::run_ensemble;
use crate::{Metadata, Table, atomic_write, schema};
use phcf_ensemble::studies::cell_checkpoint::encode_cell_checkpoint;
use phcf_ensemble::studies::shard::Shard;
use phcf_ensemble::{
    Accumulator, BlockRows, CodecError, Ensemble, Observer, decode_accumulator, encode_accumulator,
};
use phcf_scenario::Scenario;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The name of the work folder inside an output folder.
pub const WORK: &str = ".phcf-work";
/// The partial state of a shard: the states of its blocks, in order.
pub const PARTIAL_FILE: &str = "partial.bin";
/// What a finished shard was run with ([`Finished`]): how a rerun recognises its own result.
pub const SHARD_FILE: &str = "shard.json";

/// The files a finished run may hold (all replaced together by a new result).
pub const RESULT_FILES: [&str; 7] = [
    schema::TIMESERIES_FILE,
    schema::SUMMARY_FILE,
    schema::HISTOGRAMS_FILE,
    schema::TRAJECTORIES_FILE,
    schema::REPLICAS_FILE,
    PARTIAL_FILE,
    SHARD_FILE,
];

fn io(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::at_path(path, e)
}

/// What an output folder is about to receive, for [`output_folder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Job {
    /// `phcf run` or `phcf merge` of run shards: refuses a finished result or an interrupted
    /// run without `--force`.
    Run,
    /// `phcf sweep`: refuses a finished sweep or an interrupted sweep or run without `--force`.
    Sweep,
    /// `phcf merge` of sweep shards: refuses a finished sweep without `--force`.
    SweepMerge,
}

/// The folder the results go to: `out`, or else `runs/<default_name>`.
pub fn folder(out: Option<PathBuf>, default_name: &str) -> PathBuf {
    out.unwrap_or_else(|| Path::new("runs").join(default_name))
}

/// The folder of a study (`phcf convergence`, `mlmc`, `rare`): `out`, or else
/// `runs/<default_name>` ([`folder`]). A path that is a file is refused, and, for a study that
/// writes a `summary.parquet` of its own (`summary`), so is a folder holding the result of
/// `phcf run`, whose summary it would replace.
pub fn study_folder(
    out: Option<PathBuf>,
    default_name: &str,
    summary: bool,
) -> Result<PathBuf, OutputError> {
    let dir = folder(out, default_name);
    if dir.is_file() {
        let d = dir.display();
        return Err(OutputError::refused(format!("--out {d}: is a file, not a folder")));
    }
    if summary && dir.join(schema::TIMESERIES_FILE).exists() {
        return Err(OutputError::refused(format!(
            "--out {}: holds the result of `phcf run` (its summary.parquet would be replaced); \
             choose another folder",
            dir.display()
        )));
    }
    Ok(dir)
}

/// The folder the results go to ([`folder`]), checked before any work: an existing result is
/// never overwritten without `force`, and a path that is a file is refused.
pub fn output_folder(
    out: Option<PathBuf>,
    default_name: &str,
    job: Job,
    force: bool,
) -> Result<PathBuf, OutputError> {
    let dir = folder(out, default_name);
    let d = dir.display();
    if dir.is_file() {
        return Err(OutputError::refused(format!("--out {d}: is a file, not a folder")));
    }
    let (finished, what) = match job {
        Job::Run => (schema::TIMESERIES_FILE, "result"),
        Job::Sweep | Job::SweepMerge => (schema::SWEEP_FILE, "sweep"),
    };
    if dir.join(finished).exists() && !force {
        return Err(OutputError::refused(format!(
            "--out {d}: holds a finished {what}; pass --force to replace it"
        )));
    }
    let interrupted = match job {
        Job::Run => Some(("run", "run")),
        Job::Sweep => Some(("sweep or run", "sweep")),
        Job::SweepMerge => None,
    };
    if let Some((what, command)) = interrupted
        && dir.join(WORK).exists()
        && !force
    {
        return Err(OutputError::refused(format!(
            "--out {d}: holds an interrupted {what}; continue it with `phcf {command} --resume \
             {d}` or pass --force to start over"
        )));
    }
    Ok(dir)
}

/// The options of a run that a resume must repeat, stored beside the scenario.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Options {
    /// `--trajectories K`.
    pub trajectories: u64,
    /// `--per-replica`.
    pub per_replica: bool,
    /// `--shard I/N` as "I/N" ("0/1" for a whole run).
    pub shard: String,
    /// Whether the block states are kept for a merge (`--shard` was given).
    pub partial: bool,
    /// The version of phcf that started the run.
    pub version: String,
}

/// A run as a rerun must repeat it to be the same run: the resolved scenario (with the seed
/// and the replica count) and the [`Options`] (shard, the flags that change the files, the
/// version). A finished shard keeps it in [`SHARD_FILE`], written with its result.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Finished {
    /// The resolved scenario TOML, after `--set`, `--seed`, `--replicas`.
    pub scenario: String,
    /// The options of the run.
    pub options: Options,
}

impl Options {
    /// The options of a run of `ens` as the part `shard` of it (the whole run as "0/1"),
    /// keeping the block states for a merge when `partial`, by this version of phcf.
    pub fn of(ens: &Ensemble, shard: &Shard, partial: bool) -> Options {
        Options {
            trajectories: ens.trajectories(),
            per_replica: ens.per_replica(),
            shard: shard.to_string(),
            partial,
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }
}

impl Finished {
    /// The run of `s` as the part `shard` of it with its block states kept (what `--shard`
    /// writes), keeping the trajectories of replicas 0..`trajectories` and, with
    /// `per_replica`, every replica's rows.
    pub fn shard(s: &Scenario, trajectories: u64, per_replica: bool, shard: &Shard) -> Finished {
        let ens = run_ensemble(s, trajectories, per_replica);
        Finished { scenario: s.resolved.clone(), options: Options::of(&ens, shard, true) }
    }

    /// True when `dir` holds the finished result of exactly this run and no run in progress:
    /// every file the run writes and a [`SHARD_FILE`] equal to `self`. A folder finished by
    /// a phcf that wrote no [`SHARD_FILE`], or whose file cannot be read, is not recognised.
    pub fn is_in(&self, dir: &Path) -> bool {
        let o = &self.options;
        let files = [
            (schema::TIMESERIES_FILE, true),
            (schema::SUMMARY_FILE, true),
            (schema::HISTOGRAMS_FILE, true),
            (schema::TRAJECTORIES_FILE, o.trajectories > 0),
            (schema::REPLICAS_FILE, o.per_replica),
            (PARTIAL_FILE, o.partial),
        ];
        let done = files.iter().all(|(f, kept)| !kept || dir.join(f).is_file());
        done && !dir.join(WORK).exists()
            && std::fs::read_to_string(dir.join(SHARD_FILE))
                .ok()
                .and_then(|text| serde_json::from_str::<Finished>(&text).ok())
                .is_some_and(|f| f == *self)
    }

    /// Writes [`SHARD_FILE`] into `out`, the folder of the result before it is published.
    pub fn write(&self, out: &Path) -> Result<(), OutputError> {
        let text = serde_json::to_string_pretty(self).expect("a run serialises");
        let path = out.join(SHARD_FILE);
        atomic_write(&path, text.as_bytes()).map_err(|e| io(&path, e))
    }
}

/// A work folder.
#[derive(Debug)]
pub struct Work {
    /// The output folder.
    pub dir: PathBuf,
    /// `dir/.phcf-work`.
    pub path: PathBuf,
}

impl Work {
    /// The work folder of `dir` (not created).
    pub fn of(dir: &Path) -> Self {
        Work { dir: dir.to_path_buf(), path: dir.join(WORK) }
    }

    /// True when `dir` holds an interrupted run.
    pub fn exists(&self) -> bool {
        self.path.is_dir()
    }

    /// Creates a fresh work folder (removing an old one) with the scenario and options.
    pub fn create(&self, resolved: &str, options: &Options) -> Result<(), OutputError> {
        if self.path.exists() {
            std::fs::remove_dir_all(&self.path).map_err(|e| io(&self.path, e))?;
        }
        std::fs::create_dir_all(self.path.join("parts")).map_err(|e| {
            OutputError::refused(format!(
                "--out {}: cannot create the folder: {e}",
                self.dir.display()
            ))
        })?;
        let opts = serde_json::to_string_pretty(options).expect("options serialise");
        self.write("run.toml", resolved.as_bytes())?;
        self.write("run.json", opts.as_bytes())
    }

    fn write(&self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let path = self.path.join(name);
        atomic_write(&path, bytes).map_err(|e| {
            OutputError::refused(format!("--out {}: cannot write: {e}", self.dir.display()))
        })
    }

    /// The scenario and options of an interrupted run ([`Work::load`], the scenario parsed
    /// again from its resolved text).
    pub fn load_scenario(&self) -> Result<(Scenario, Options), OutputError> {
        let (text, opts) = self.load()?;
        let origin = format!("{}", self.path.join("run.toml").display());
        let scenario = phcf_scenario::parse(&text, &origin, &[])
            .map_err(|e| OutputError::refused(e.to_string()))?;
        Ok((scenario, opts))
    }

    /// The scenario text and options of an interrupted run.
    pub fn load(&self) -> Result<(String, Options), OutputError> {
        let read = |name: &str| {
            let p = self.path.join(name);
            std::fs::read_to_string(&p).map_err(|e| {
                OutputError::refused(format!(
                    "--resume {}: no interrupted run to resume ({}: {e})",
                    self.dir.display(),
                    p.display()
                ))
            })
        };
        let (toml, json) = (read("run.toml")?, read("run.json")?);
        let opts: Options = serde_json::from_str(&json).map_err(|e| {
            OutputError::refused(format!(
                "--resume {}: run.json is damaged: {e}",
                self.dir.display()
            ))
        })?;
        Ok((toml, opts))
    }

    /// Writes the checkpoint: the accumulator after its last folded block.
    pub fn checkpoint(&self, acc: &Accumulator) -> Result<(), OutputError> {
        atomic_write(&self.path.join("checkpoint.bin"), &encode_accumulator(acc))
            .map_err(|e| io(&self.path, e))
    }

    /// The checkpoint, if one was written; the rows and block states of blocks past it are
    /// removed, since the resumed run writes them again.
    pub fn restore(&self) -> Result<Option<Accumulator>, OutputError> {
        let path = self.path.join("checkpoint.bin");
        if !path.exists() {
            return Ok(None);
        }
        let bytes = std::fs::read(&path).map_err(|e| io(&path, e))?;
        let (acc, _) = decode_accumulator(&bytes).map_err(|e: CodecError| io(&path, e))?;
        for (b, part) in self.parts()? {
            if b >= acc.next() {
                std::fs::remove_file(&part).map_err(|e| io(&part, e))?;
            }
        }
        Ok(Some(acc))
    }

    fn part(&self, kind: &str, block: u64) -> PathBuf {
        self.path.join("parts").join(format!("{block:012}.{kind}"))
    }

    /// Every part file with its block, in block order.
    fn parts(&self) -> Result<Vec<(u64, PathBuf)>, OutputError> {
        let dir = self.path.join("parts");
        let mut parts = Vec::new();
        for entry in std::fs::read_dir(&dir).map_err(|e| io(&dir, e))? {
            let path = entry.map_err(|e| io(&dir, e))?.path();
            let block = path
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.split('.').next().and_then(|b| b.parse::<u64>().ok()));
            if let (Some(b), false) = (block, path.to_string_lossy().contains(".tmp-")) {
                parts.push((b, path));
            }
        }
        parts.sort();
        Ok(parts)
    }

    /// Stores a part of kind `kind` for `block`: a Parquet batch of rows.
    pub fn put_rows(&self, kind: &str, block: u64, table: &Table) -> Result<(), OutputError> {
        let meta = Metadata::default();
        crate::write_table(&self.part(kind, block), table, &meta).map_err(|e| io(&self.path, e))
    }

    /// Stores the state of `block` (shards keep every block's state for the merge).
    pub fn put_block(&self, block: u64, acc: &Accumulator) -> Result<(), OutputError> {
        atomic_write(&self.part("state", block), &encode_accumulator(acc))
            .map_err(|e| io(&self.path, e))
    }

    /// The sink that streams the kept trajectories into part files as the replicas run, with
    /// the run's metadata `meta`; `single` when the run keeps one replica
    /// ([`row_files::keeps_one`]), whose part is then the final file.
    pub fn trajectory_parts(&self, meta: &Metadata, single: bool) -> TrajectoryParts {
        TrajectoryParts::new(self.path.join("parts"), meta, single)
    }

    /// Concatenates the row parts of `kind` into `out`, a file of `schema`, one batch per
    /// block, a piece at a time ([`row_files::concat_blocks`]). The single trajectory part of
    /// a run that keeps one replica (`single`) is the final file already: it is moved.
    pub fn gather_rows(
        &self,
        kind: &str,
        out: &Path,
        schema: schema::Schema,
        meta: &Metadata,
        single: bool,
    ) -> Result<(), OutputError> {
        let parts: Vec<PathBuf> =
            self.parts()?.into_iter().filter(|(_, p)| ends(p, kind)).map(|(_, p)| p).collect();
        if let ([part], true) = (&parts[..], single && kind == row_files::TRAJ) {
            return std::fs::rename(part, out).map_err(|e| io(out, e));
        }
        row_files::concat_blocks(&parts, out, schema, meta).map_err(|e| io(out, e))
    }

    /// Concatenates the block states into the shard's partial state `out`.
    pub fn gather_blocks(&self, out: &Path) -> Result<(), OutputError> {
        let mut bytes = Vec::new();
        for (_, part) in self.parts()?.into_iter().filter(|(_, p)| ends(p, "state")) {
            bytes.extend(std::fs::read(&part).map_err(|e| io(&part, e))?);
        }
        atomic_write(out, &bytes).map_err(|e| io(out, e))
    }

    /// The folder the final files are written to before they are moved into `dir`.
    pub fn out(&self) -> Result<PathBuf, OutputError> {
        fresh_dir(&self.path.join("out"))
    }

    /// Moves the finished files into `dir`, removes the files of an older result that this
    /// one does not have, then the work folder.
    pub fn publish(&self) -> Result<(), OutputError> {
        publish(&self.path.join("out"), &self.dir, &RESULT_FILES)?;
        std::fs::remove_dir_all(&self.path).map_err(|e| io(&self.path, e))
    }
}

/// `dir`, emptied (removed and created again).
pub(crate) fn fresh_dir(dir: &Path) -> Result<PathBuf, OutputError> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| io(dir, e))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    Ok(dir.to_path_buf())
}

fn ends(p: &Path, kind: &str) -> bool {
    p.extension().is_some_and(|e| e == kind)
}

/// Moves the files or folders `names` of `from` into `dir` (each rename is atomic), removing
/// those of `dir` that `from` does not have.
pub fn publish(from: &Path, dir: &Path, names: &[&str]) -> Result<(), OutputError> {
    for name in names {
        let (src, dst) = (from.join(name), dir.join(name));
        if dst.is_dir() {
            std::fs::remove_dir_all(&dst).map_err(|e| io(&dst, e))?;
        }
        if src.exists() {
            std::fs::rename(&src, &dst).map_err(|e| io(&dst, e))?;
        } else if dst.exists() {
            std::fs::remove_file(&dst).map_err(|e| io(&dst, e))?;
        }
    }
    Ok(())
}

/// What a [`Saver`] saves.
#[derive(Debug)]
enum Target<'a> {
    /// A run: the rows of each block, the block states (shards), the checkpoint.
    Run { work: &'a Work, keep_blocks: bool },
    /// A sweep's cell: the checkpoint of the cell in progress at `path`.
    Cell { path: &'a Path, cell: u32 },
}

/// The observer of a run or a sweep cell that stores what it must and checkpoints every so
/// often; a failure stops the run and is kept for [`Saver::take_error`].
#[derive(Debug)]
pub struct Saver<'a> {
    target: Target<'a>,
    every: Duration,
    last: Instant,
    error: Option<OutputError>,
}

impl<'a> Saver<'a> {
    /// The saver of a run in `work`, keeping every block's state when `keep_blocks`.
    pub fn run(work: &'a Work, keep_blocks: bool, every: Duration) -> Self {
        Self::new(Target::Run { work, keep_blocks }, every)
    }

    /// The saver of the sweep's cell `cell`, checkpointing to `path`.
    pub fn cell(path: &'a Path, cell: u32, every: Duration) -> Self {
        Self::new(Target::Cell { path, cell }, every)
    }

    fn new(target: Target<'a>, every: Duration) -> Self {
        Saver { target, every, last: Instant::now(), error: None }
    }

    /// Writes the checkpoint of `acc` now.
    pub fn checkpoint(&self, acc: &Accumulator) -> Result<(), OutputError> {
        match self.target {
            Target::Run { work, .. } => work.checkpoint(acc),
            Target::Cell { path, cell } => {
                atomic_write(path, &encode_cell_checkpoint(cell, acc)).map_err(|e| io(path, e))
            }
        }
    }

    /// The failure that stopped the run, if one did.
    pub fn take_error(&mut self) -> Option<OutputError> {
        self.error.take()
    }

    fn keep(&mut self, r: Result<(), OutputError>) -> Result<(), String> {
        r.map_err(|e| {
            let msg = e.to_string();
            self.error = Some(e);
            msg
        })
    }
}

impl Observer for Saver<'_> {
    fn block(&mut self, block: &Accumulator, rows: &BlockRows) -> Result<(), String> {
        let Target::Run { work, keep_blocks } = self.target else { return Ok(()) };
        let b = block.blocks().start;
        let mut r = match rows.trajectories.error() {
            Some(e) => Err(OutputError::Failed(e.to_string())),
            None => Ok(()),
        };
        // Rows kept in memory (an ensemble without a trajectory sink).
        if !rows.trajectories.rows().is_empty() {
            r = r.and_then(|_| work.put_rows("traj", b, &crate::trajectories_table(rows)));
        }
        if !rows.replicas.is_empty() {
            r = r.and_then(|_| work.put_rows("reps", b, &crate::replicas_table(rows)));
        }
        if keep_blocks {
            r = r.and_then(|_| work.put_block(b, block));
        }
        self.keep(r)
    }

    fn folded(&mut self, acc: &Accumulator) -> Result<(), String> {
        if self.last.elapsed() >= self.every && !acc.is_complete() {
            self.last = Instant::now();
            let r = self.checkpoint(acc);
            return self.keep(r);
        }
        Ok(())
    }
}
