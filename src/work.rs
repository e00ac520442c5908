//! The work folder of a run in progress, `DIR/.phcf-work/`: the resolved scenario and options,
//! the checkpoint, the rows and block states written so far. Every file in it is written
//! atomically, so a run killed at any moment leaves a consistent folder to resume from; the
//! results are moved into `DIR` only when the run is complete.

use crate::fail::{Fail, bad_input};
use phcf_ensemble::{Accumulator, CodecError, decode_accumulator, encode_accumulator};
use phcf_output::{TableWriter, atomic_write, read_table, schema};
use std::path::{Path, PathBuf};

/// The name of the work folder inside an output folder.
pub(crate) const WORK: &str = ".phcf-work";
/// The partial state of a shard: the states of its blocks, in order.
pub(crate) const PARTIAL_FILE: &str = "partial.bin";

/// The files a finished run may hold (all replaced together by a new result).
pub(crate) const RESULT_FILES: [&str; 6] = [
    schema::TIMESERIES_FILE,
    schema::SUMMARY_FILE,
    schema::HISTOGRAMS_FILE,
    schema::TRAJECTORIES_FILE,
    schema::REPLICAS_FILE,
    PARTIAL_FILE,
];

/// The options of a run that a resume must repeat, stored beside the scenario.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Options {
    /// `--trajectories K`.
    pub(crate) trajectories: u64,
    /// `--per-replica`.
    pub(crate) per_replica: bool,
    /// `--shard I/N` as "I/N" ("0/1" for a whole run).
    pub(crate) shard: String,
    /// Whether the block states are kept for a merge (`--shard` was given).
    pub(crate) partial: bool,
    /// The version of phcf that started the run.
    pub(crate) version: String,
}

/// A work folder.
pub(crate) struct Work {
    /// The output folder.
    pub(crate) dir: PathBuf,
    /// `dir/.phcf-work`.
    pub(crate) path: PathBuf,
}

fn io(path: &Path, e: impl std::fmt::Display) -> Fail {
    Fail::Io(format!("{}: {e}", path.display()))
}

impl Work {
    /// The work folder of `dir` (not created).
    pub(crate) fn of(dir: &Path) -> Self {
        Work { dir: dir.to_path_buf(), path: dir.join(WORK) }
    }

    /// True when `dir` holds an interrupted run.
    pub(crate) fn exists(&self) -> bool {
        self.path.is_dir()
    }

    /// Creates a fresh work folder (removing an old one) with the scenario and options.
    pub(crate) fn create(&self, resolved: &str, options: &Options) -> Result<(), Fail> {
        if self.path.exists() {
            std::fs::remove_dir_all(&self.path).map_err(|e| io(&self.path, e))?;
        }
        std::fs::create_dir_all(self.path.join("parts")).map_err(|e| {
            bad_input(format!("--out {}: cannot create the folder: {e}", self.dir.display()))
        })?;
        let opts = serde_json::to_string_pretty(options).expect("options serialise");
        self.write("run.toml", resolved.as_bytes())?;
        self.write("run.json", opts.as_bytes())
    }

    fn write(&self, name: &str, bytes: &[u8]) -> Result<(), Fail> {
        let path = self.path.join(name);
        atomic_write(&path, bytes)
            .map_err(|e| bad_input(format!("--out {}: cannot write: {e}", self.dir.display())))
    }

    /// The scenario text and options of an interrupted run.
    pub(crate) fn load(&self) -> Result<(String, Options), Fail> {
        let read = |name: &str| {
            let p = self.path.join(name);
            std::fs::read_to_string(&p).map_err(|e| {
                bad_input(format!(
                    "--resume {}: no interrupted run to resume ({}: {e})",
                    self.dir.display(),
                    p.display()
                ))
            })
        };
        let (toml, json) = (read("run.toml")?, read("run.json")?);
        let opts: Options = serde_json::from_str(&json).map_err(|e| {
            bad_input(format!("--resume {}: run.json is damaged: {e}", self.dir.display()))
        })?;
        Ok((toml, opts))
    }

    /// Writes the checkpoint: the accumulator after its last folded block.
    pub(crate) fn checkpoint(&self, acc: &Accumulator) -> Result<(), Fail> {
        atomic_write(&self.path.join("checkpoint.bin"), &encode_accumulator(acc))
            .map_err(|e| io(&self.path, e))
    }

    /// The checkpoint, if one was written; the rows and block states of blocks past it are
    /// removed, since the resumed run writes them again.
    pub(crate) fn restore(&self) -> Result<Option<Accumulator>, Fail> {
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
    fn parts(&self) -> Result<Vec<(u64, PathBuf)>, Fail> {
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

    /// Stores a part of kind `kind` for `block`: a Parquet batch of rows or a block state.
    pub(crate) fn put_rows(
        &self,
        kind: &str,
        block: u64,
        table: &phcf_output::Table,
    ) -> Result<(), Fail> {
        let meta = phcf_output::Metadata::default();
        phcf_output::write_table(&self.part(kind, block), table, &meta)
            .map_err(|e| io(&self.path, e))
    }

    /// Stores the state of `block` (shards keep every block's state for the merge).
    pub(crate) fn put_block(&self, block: u64, acc: &Accumulator) -> Result<(), Fail> {
        atomic_write(&self.part("state", block), &encode_accumulator(acc))
            .map_err(|e| io(&self.path, e))
    }

    /// Concatenates the row parts of `kind` into `out`, a file of `schema`.
    pub(crate) fn gather_rows(
        &self,
        kind: &str,
        out: &Path,
        schema: phcf_output::schema::Schema,
        meta: &phcf_output::Metadata,
    ) -> Result<(), Fail> {
        let mut w = TableWriter::create(out, schema, meta).map_err(|e| io(out, e))?;
        for (_, part) in self.parts()?.into_iter().filter(|(_, p)| ends(p, kind)) {
            let (t, _) = read_table(&part).map_err(|e| io(&part, e))?;
            w.write_batch(&t).map_err(|e| io(out, e))?;
        }
        w.finish().map_err(|e| io(out, e))
    }

    /// Concatenates the block states into the shard's partial state `out`.
    pub(crate) fn gather_blocks(&self, out: &Path) -> Result<(), Fail> {
        let mut bytes = Vec::new();
        for (_, part) in self.parts()?.into_iter().filter(|(_, p)| ends(p, "state")) {
            bytes.extend(std::fs::read(&part).map_err(|e| io(&part, e))?);
        }
        atomic_write(out, &bytes).map_err(|e| io(out, e))
    }

    /// The folder the final files are written to before they are moved into `dir`.
    pub(crate) fn out(&self) -> Result<PathBuf, Fail> {
        let out = self.path.join("out");
        if out.exists() {
            std::fs::remove_dir_all(&out).map_err(|e| io(&out, e))?;
        }
        std::fs::create_dir_all(&out).map_err(|e| io(&out, e))?;
        Ok(out)
    }

    /// Moves the finished files into `dir`, removes the files of an older result that this
    /// one does not have, then the work folder.
    pub(crate) fn publish(&self) -> Result<(), Fail> {
        publish(&self.path.join("out"), &self.dir)?;
        std::fs::remove_dir_all(&self.path).map_err(|e| io(&self.path, e))
    }
}

fn ends(p: &Path, kind: &str) -> bool {
    p.extension().is_some_and(|e| e == kind)
}

/// Moves the result files of `from` into `dir` (each rename is atomic), removing the result
/// files of `dir` that `from` does not have.
pub(crate) fn publish(from: &Path, dir: &Path) -> Result<(), Fail> {
    for name in RESULT_FILES {
        let (src, dst) = (from.join(name), dir.join(name));
        if src.exists() {
            std::fs::rename(&src, &dst).map_err(|e| io(&dst, e))?;
        } else if dst.exists() {
            std::fs::remove_file(&dst).map_err(|e| io(&dst, e))?;
        }
    }
    Ok(())
}
