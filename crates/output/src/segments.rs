//! Large row files written and read in pieces of bounded size, with the bytes of a file written
//! one batch per segment.
//!
//! The Parquet writer cuts a batch into row groups of [`ROW_GROUP_ROWS`] rows and each row
//! group's part of it into mini-batches of 1024 values from the part's first row; its pages
//! (and so the file's bytes) depend on those mini-batches only. A [`SegmentWriter`] takes the
//! rows of a segment (a block of a run, which the run's files have always written as one batch)
//! in pieces of any size and hands them to the writer in batches of [`PIECE`] rows counted from
//! the segment's first row or from the last row-group boundary, whichever is later, never
//! across a row-group boundary: the same mini-batches, so the same bytes as one batch per
//! segment, while at most [`PIECE`] rows wait in memory (and one row group in the writer).
//! [`Batches`] reads a file back [`PIECE`] rows at a time.

use crate::{Column, ColumnType, Metadata, OutputError, Table, TableWriter, convert, writer};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use std::fs::File;
use std::path::{Path, PathBuf};

/// Rows per batch handed to the Parquet writer: a multiple of its mini-batch (1024 rows) that
/// divides [`ROW_GROUP_ROWS`](crate::ROW_GROUP_ROWS).
pub const PIECE: usize = 1 << 16;

/// A Parquet file whose bytes are those of [`TableWriter::write_batch`] once per segment,
/// written a piece at a time.
pub struct SegmentWriter {
    writer: TableWriter,
    /// Rows per row group.
    group: u64,
    /// Rows handed to the writer.
    written: u64,
    /// Where the writer's current mini-batches are counted from.
    anchor: u64,
    /// Rows not handed yet (at most [`PIECE`]).
    pending: Table,
}

impl SegmentWriter {
    /// Creates the file at `path` (atomically, see [`TableWriter`]) with the columns `fields`
    /// and `meta`, in row groups of [`ROW_GROUP_ROWS`](crate::ROW_GROUP_ROWS) rows.
    pub fn create(
        path: &Path,
        fields: &[(&str, ColumnType)],
        meta: &Metadata,
    ) -> Result<Self, OutputError> {
        Self::with_row_groups(path, fields, meta, writer::ROW_GROUP_ROWS)
    }

    /// As [`SegmentWriter::create`], in row groups of `group` rows (a multiple of [`PIECE`]).
    pub(crate) fn with_row_groups(
        path: &Path,
        fields: &[(&str, ColumnType)],
        meta: &Metadata,
        group: usize,
    ) -> Result<Self, OutputError> {
        assert!(group.is_multiple_of(PIECE), "a row group of whole pieces");
        let writer = TableWriter::with_row_groups(path, fields, meta, group)?;
        let columns = fields.iter().map(|(n, t)| (n.to_string(), Column::empty(*t))).collect();
        let pending = Table { columns };
        Ok(SegmentWriter { writer, group: group as u64, written: 0, anchor: 0, pending })
    }

    /// Starts a new segment: the rows pushed so far are handed over.
    pub fn segment(&mut self) -> Result<(), OutputError> {
        self.hand(true)?;
        self.anchor = self.written;
        Ok(())
    }

    /// Appends the rows of `table` (of the file's columns) to the current segment.
    pub fn push(&mut self, table: &Table) -> Result<(), OutputError> {
        let expected: Vec<(String, ColumnType)> =
            self.pending.columns.iter().map(|(n, c)| (n.clone(), c.column_type())).collect();
        let expected: Vec<(&str, ColumnType)> =
            expected.iter().map(|(n, t)| (n.as_str(), *t)).collect();
        table.check(&expected)?;
        let n = table.num_rows();
        let mut from = 0;
        while from < n {
            let room = self.next_cut() - self.written - self.pending.num_rows() as u64;
            let take = (room as usize).min(n - from);
            for ((_, into), (_, col)) in self.pending.columns.iter_mut().zip(&table.columns) {
                into.extend_from(col, from..from + take);
            }
            from += take;
            self.hand(false)?;
        }
        Ok(())
    }

    /// The row at which the writer's next batch must end: a whole number of pieces from the
    /// anchor, and no further than the end of the current row group.
    fn next_cut(&self) -> u64 {
        let group_end = (self.written / self.group + 1) * self.group;
        let piece_end =
            self.anchor + ((self.written - self.anchor) / PIECE as u64 + 1) * PIECE as u64;
        group_end.min(piece_end)
    }

    /// Hands the pending rows over when they reach the next cut (or when `all`).
    fn hand(&mut self, all: bool) -> Result<(), OutputError> {
        let n = self.pending.num_rows() as u64;
        if n == 0 || (!all && self.written + n < self.next_cut()) {
            return Ok(());
        }
        self.writer.write_batch(&self.pending)?;
        self.written += n;
        if self.written.is_multiple_of(self.group) {
            self.anchor = self.written;
        }
        self.pending.columns.iter_mut().for_each(|(_, c)| c.clear());
        Ok(())
    }

    /// Hands over the last rows, writes the footer and renames the file into place.
    pub fn finish(mut self) -> Result<(), OutputError> {
        self.hand(true)?;
        self.writer.finish()
    }
}

/// The rows of a Parquet file, [`PIECE`] rows at a time.
pub struct Batches {
    reader: ParquetRecordBatchReader,
    names: Vec<(String, ColumnType)>,
    path: PathBuf,
}

impl Batches {
    /// Opens `path`.
    pub fn open(path: &Path) -> Result<Self, OutputError> {
        Self::open_inner(path, None)
    }

    /// Opens `path` to read its column `name` alone.
    pub fn open_column(path: &Path, name: &str) -> Result<Self, OutputError> {
        Self::open_inner(path, Some(name))
    }

    fn open_inner(path: &Path, column: Option<&str>) -> Result<Self, OutputError> {
        let inner = || -> Result<Self, OutputError> {
            let mut builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path)?)?;
            if let Some(name) = column {
                let mask = ProjectionMask::columns(builder.parquet_schema(), [name]);
                builder = builder.with_projection(mask);
            }
            let names = builder
                .schema()
                .fields()
                .iter()
                .filter(|f| column.is_none_or(|c| f.name() == c))
                .map(|f| Ok((f.name().clone(), convert::column_type(f)?)))
                .collect::<Result<Vec<_>, OutputError>>()?;
            let reader = builder.with_batch_size(PIECE).build()?;
            Ok(Batches { reader, names, path: path.to_path_buf() })
        };
        inner().map_err(|e| e.at(path))
    }

    /// The next batch, or None at the end.
    pub fn next_table(&mut self) -> Result<Option<Table>, OutputError> {
        let Some(batch) = self.reader.next() else { return Ok(None) };
        let inner = || -> Result<Table, OutputError> {
            let batch = batch?;
            let mut columns = Vec::with_capacity(self.names.len());
            for ((name, ty), array) in self.names.iter().zip(batch.columns()) {
                let mut c = Column::empty(*ty);
                convert::append(&mut c, name, array.as_ref())?;
                columns.push((name.clone(), c));
            }
            Ok(Table { columns })
        };
        inner().map(Some).map_err(|e| e.at(&self.path))
    }
}
