//! The kept trajectories of a block (`--trajectories K`): in memory, or streamed to a
//! [`TrajectorySink`] as the replicas run, so that a run's memory does not grow with record
//! times × vehicles.
//!
//! Each kept replica's rows come in file order (record time, then vehicle), so a replica is
//! one stream: with a sink, its first row opens a [`TrajectoryWriter`] of that replica and
//! every record is handed to it at once; the writers are finished, in replica order, when the
//! block is done ([`Trajectories::seal`]), before the block is handed to the run's observer
//! (and so before any checkpoint that counts the block). Without a sink the rows are kept in
//! memory as [`TrajectoryRow`]s.

use crate::runner::TrajectoryRow;
use std::sync::Arc;

/// Where the kept trajectories of a run go as they are simulated (the output folder's part
/// files, in phcf-output).
pub trait TrajectorySink: Send + Sync {
    /// A writer for the rows of replica `replica`, which come in file order.
    ///
    /// # Errors
    /// A message when the writer cannot be made (the run stops with it).
    fn open(&self, replica: u64) -> Result<Box<dyn TrajectoryWriter>, String>;
}

/// The rows of one kept replica, written as they come.
pub trait TrajectoryWriter: Send {
    /// Appends `rows` (the next rows of the replica, in file order).
    ///
    /// # Errors
    /// A message when they cannot be written.
    fn write(&mut self, rows: &[TrajectoryRow]) -> Result<(), String>;
    /// Makes the rows written durable and visible (the writer's file is complete).
    ///
    /// # Errors
    /// A message when they cannot be.
    fn finish(self: Box<Self>) -> Result<(), String>;
}

/// A [`TrajectorySink`] shared by the clones of an ensemble.
#[derive(Clone)]
pub(crate) struct SharedSink(pub(crate) Arc<dyn TrajectorySink>);

impl std::fmt::Debug for SharedSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TrajectorySink")
    }
}

/// A replica streamed to a sink.
struct Streamed {
    replica: u64,
    rows: u64,
    /// None once finished (or when it could not be opened).
    writer: Option<Box<dyn TrajectoryWriter>>,
}

/// The kept trajectories of a block (or of a group or lane of it), in replica order.
#[derive(Default)]
pub struct Trajectories {
    /// The rows kept in memory (no sink).
    rows: Vec<TrajectoryRow>,
    /// The replicas streamed to the sink, in order.
    streamed: Vec<Streamed>,
    /// The rows of one record, reused.
    scratch: Vec<TrajectoryRow>,
    /// The first failure of a writer.
    error: Option<String>,
}

impl std::fmt::Debug for Trajectories {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let streamed: Vec<(u64, u64)> = self.streamed.iter().map(|s| (s.replica, s.rows)).collect();
        f.debug_struct("Trajectories")
            .field("rows", &self.rows.len())
            .field("streamed", &streamed)
            .field("error", &self.error)
            .finish()
    }
}

impl Trajectories {
    /// The rows kept in memory (none when they were streamed to a sink).
    pub fn rows(&self) -> &[TrajectoryRow] {
        &self.rows
    }

    /// The replicas streamed to a sink, with their row counts, in order.
    pub fn streamed(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        self.streamed.iter().map(|s| (s.replica, s.rows))
    }

    /// True when no row was kept or streamed.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty() && self.streamed.is_empty()
    }

    /// The first failure of a sink or writer, if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Appends the trajectories of `other` (of replicas after these).
    pub fn extend(&mut self, other: Trajectories) {
        self.rows.extend(other.rows);
        self.streamed.extend(other.streamed);
        if self.error.is_none() {
            self.error = other.error;
        }
    }

    /// The record at time `t` of replica `replica`: vehicle n (1-based) at `positions[n-1]`
    /// (on the ring) with speed `speeds[n-1]`; into the sink when there is one.
    pub(crate) fn record(
        &mut self,
        sink: Option<&SharedSink>,
        replica: u64,
        t: f64,
        positions: impl Iterator<Item = f64>,
        speeds: &[f64],
    ) {
        let row = |(v, (position, &speed)): (usize, (f64, &f64))| TrajectoryRow {
            replica,
            t,
            vehicle: v as u32 + 1,
            position,
            speed,
        };
        let Some(sink) = sink else {
            self.rows.extend(positions.zip(speeds).enumerate().map(row));
            return;
        };
        if self.streamed.last().is_none_or(|s| s.replica != replica) {
            let writer = match sink.0.open(replica) {
                Ok(w) => Some(w),
                Err(e) => {
                    self.error.get_or_insert(e);
                    None
                }
            };
            self.streamed.push(Streamed { replica, rows: 0, writer });
        }
        self.scratch.clear();
        self.scratch.extend(positions.zip(speeds).enumerate().map(row));
        let s = self.streamed.last_mut().expect("pushed above");
        s.rows += self.scratch.len() as u64;
        if let Some(w) = &mut s.writer
            && let Err(e) = w.write(&self.scratch)
        {
            self.error.get_or_insert(e);
            s.writer = None;
        }
    }

    /// Finishes every open writer, in replica order (the block is done).
    pub(crate) fn seal(&mut self) {
        for s in &mut self.streamed {
            if let Some(w) = s.writer.take()
                && let Err(e) = w.finish()
            {
                self.error.get_or_insert(e);
            }
        }
        self.scratch = Vec::new();
    }
}
