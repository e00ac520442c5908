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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tests::TestDir;
    use crate::{ROW_GROUP_ROWS, read_table, schema};

    /// `n` rows of trajectory columns from `seed`: values that neither repeat nor compress
    /// away, so pages and dictionaries fill as in a run.
    fn rows(n: usize, seed: u64) -> Table {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let position: Vec<f64> = (0..n).map(|_| 100.0 * next()).collect();
        let speed: Vec<f64> = (0..n).map(|_| 2.0 + next()).collect();
        Table::new()
            .with("replica", Column::U64(vec![seed; n]))
            .with("t", Column::F64((0..n).map(|i| (i / 1000) as f64 * 0.1).collect()))
            .with("vehicle", Column::U32((0..n).map(|i| (i % 1000) as u32 + 1).collect()))
            .with("position", Column::F64(position))
            .with("speed", Column::F64(speed))
    }

    fn slice(t: &Table, r: std::ops::Range<usize>) -> Table {
        Table { columns: t.columns.iter().map(|(n, c)| (n.clone(), c.select(r.clone()))).collect() }
    }

    /// Pieces of `t` of uneven sizes (up to 150 000 rows, none a multiple of 1024).
    fn pieces(t: &Table) -> Vec<Table> {
        let (mut out, mut from, mut k) = (Vec::new(), 0, 0usize);
        while from < t.num_rows() {
            let to = (from + 1 + (k * 48_611) % 150_000).min(t.num_rows());
            out.push(slice(t, from..to));
            (from, k) = (to, k + 1);
        }
        out
    }

    /// Segments pushed in uneven pieces give the bytes of one `write_batch` per segment, over
    /// three row groups with segments starting inside them; and the negative control: the
    /// same pieces handed straight to the Parquet writer give other bytes (the alignment is
    /// what keeps them).
    #[test]
    fn pieces_give_the_bytes_of_one_batch_per_segment() {
        let dir = TestDir::new("segments");
        let segments: Vec<Table> = [1_000_003, 17, 0, 900_000, 500_001]
            .iter()
            .enumerate()
            .map(|(k, &n)| rows(n, k as u64 + 1))
            .collect();
        assert!(segments.iter().map(Table::num_rows).sum::<usize>() > 2 * ROW_GROUP_ROWS);
        let meta = Metadata { seed: 3, ..Metadata::default() };
        let whole = dir.0.join("whole.parquet");
        let mut w = TableWriter::create(&whole, schema::TRAJECTORIES, &meta).unwrap();
        segments.iter().for_each(|t| w.write_batch(t).unwrap());
        w.finish().unwrap();
        let streamed = dir.0.join("streamed.parquet");
        let mut s = SegmentWriter::create(&streamed, schema::TRAJECTORIES, &meta).unwrap();
        let direct = dir.0.join("direct.parquet");
        let mut d = TableWriter::create(&direct, schema::TRAJECTORIES, &meta).unwrap();
        for t in &segments {
            s.segment().unwrap();
            for p in pieces(t) {
                s.push(&p).unwrap();
                d.write_batch(&p).unwrap();
            }
        }
        s.finish().unwrap();
        d.finish().unwrap();
        let bytes = |p: &Path| std::fs::read(p).unwrap();
        assert!(bytes(&whole) == bytes(&streamed), "the streamed file's bytes differ");
        assert!(bytes(&whole) != bytes(&direct), "the control: unaligned pieces, other bytes");
        // And read back a piece at a time: the same rows as the whole file.
        let mut b = Batches::open(&streamed).unwrap();
        let (all, _) = read_table(&streamed).unwrap();
        let mut at = 0;
        while let Some(t) = b.next_table().unwrap() {
            assert!(t.num_rows() <= PIECE);
            assert_eq!(t, slice(&all, at..at + t.num_rows()));
            at += t.num_rows();
        }
        assert_eq!(at, all.num_rows());
    }
}
