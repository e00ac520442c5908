//! Writing tables to Parquet: a streaming [`TableWriter`] and the one-shot [`write_table`].

use std::collections::{BTreeSet, HashMap};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_schema::{Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::atomic::TempPath;
use crate::{ColumnType, Metadata, OutputError, Table, convert};

/// Rows per Parquet row group.
pub const ROW_GROUP_ROWS: usize = 1 << 20;

/// Writes `table` to the Parquet file `path` atomically, with `meta` as key-value metadata.
///
/// The schema is the table's own; check it first with [`Table::check`] against a constant of
/// [`schema`](crate::schema). Ragged columns are refused. See [`TableWriter`] for the format.
pub fn write_table(path: &Path, table: &Table, meta: &Metadata) -> Result<(), OutputError> {
    table.check_lengths().map_err(|e| e.at(path))?;
    let mut writer = TableWriter::create(path, &table.schema(), meta)?;
    writer.write_batch(table)?;
    writer.finish()
}

/// A Parquet file written batch by batch, for tables too big to hold at once.
///
/// The file has zstd-compressed columns in row groups of [`ROW_GROUP_ROWS`] rows; Float64,
/// UInt64, UInt32 and Utf8 columns, non-nullable but for [`ColumnType::OptF64`] and [`ColumnType::OptUtf8`]. The map of
/// [`Metadata::to_map`] is stored twice: as the file's key-value metadata (which Polars reads)
/// and as the Arrow schema's metadata (which pyarrow reads).
///
/// Rows go to a temporary file beside `path`; [`TableWriter::finish`] renames it over `path`.
/// Until then an existing file at `path` is untouched, and dropping the writer, or a failed
/// `finish`, removes the temporary file.
pub struct TableWriter {
    // Field order matters: the writer (and its file) drops before the temporary file is removed.
    writer: ArrowWriter<File>,
    arrow_schema: SchemaRef,
    fields: Vec<(String, ColumnType)>,
    temp: TempPath,
    path: PathBuf,
}

impl TableWriter {
    /// Creates the temporary file for `path` and writes the Parquet header.
    ///
    /// `fields` are the columns' names and types, in order, e.g.
    /// [`schema::TRAJECTORIES`](crate::schema::TRAJECTORIES); at least one, with distinct
    /// names. The parent directory must exist.
    pub fn create(
        path: &Path,
        fields: &[(&str, ColumnType)],
        meta: &Metadata,
    ) -> Result<TableWriter, OutputError> {
        Self::with_row_groups(path, fields, meta, ROW_GROUP_ROWS)
    }

    /// As [`TableWriter::create`], in row groups of `rows` rows (for work files only: the
    /// output folder's files have row groups of [`ROW_GROUP_ROWS`]).
    pub(crate) fn with_row_groups(
        path: &Path,
        fields: &[(&str, ColumnType)],
        meta: &Metadata,
        rows: usize,
    ) -> Result<TableWriter, OutputError> {
        Self::create_inner(path, fields, meta, rows).map_err(|e| e.at(path))
    }

    fn create_inner(
        path: &Path,
        fields: &[(&str, ColumnType)],
        meta: &Metadata,
        rows: usize,
    ) -> Result<TableWriter, OutputError> {
        if fields.is_empty() {
            return Err(OutputError::SchemaMismatch { detail: "a table needs a column".into() });
        }
        let mut seen = BTreeSet::new();
        if let Some((name, _)) = fields.iter().find(|(name, _)| !seen.insert(*name)) {
            return Err(OutputError::SchemaMismatch {
                detail: format!("column name `{name}` appears twice"),
            });
        }
        let map = meta.to_map();
        let arrow_schema = Arc::new(Schema::new_with_metadata(
            fields.iter().map(|(name, ty)| convert::field(name, *ty)).collect::<Vec<_>>(),
            map.iter().map(|(k, v)| (k.clone(), v.clone())).collect::<HashMap<_, _>>(),
        ));
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .set_max_row_group_row_count(Some(rows))
            .set_key_value_metadata(Some(
                map.into_iter().map(|(k, v)| KeyValue::new(k, v)).collect(),
            ))
            .build();
        let (temp, file) = TempPath::create(path)?;
        let writer = ArrowWriter::try_new(file, Arc::clone(&arrow_schema), Some(props))?;
        Ok(TableWriter {
            writer,
            arrow_schema,
            fields: fields.iter().map(|(n, t)| (n.to_string(), *t)).collect(),
            temp,
            path: path.to_path_buf(),
        })
    }

    /// Appends the rows of `table`, whose columns must match the schema given to
    /// [`TableWriter::create`] and have equal lengths. A table that does not is refused before
    /// anything is written, and the writer stays usable.
    pub fn write_batch(&mut self, table: &Table) -> Result<(), OutputError> {
        self.write_inner(table).map_err(|e| e.at(&self.path))
    }

    fn write_inner(&mut self, table: &Table) -> Result<(), OutputError> {
        let expected: Vec<(&str, ColumnType)> =
            self.fields.iter().map(|(n, t)| (n.as_str(), *t)).collect();
        table.check(&expected)?;
        let arrays = table.columns.iter().map(|(_, c)| convert::to_array(c)).collect();
        let batch = RecordBatch::try_new(Arc::clone(&self.arrow_schema), arrays)?;
        self.writer.write(&batch)?;
        Ok(())
    }

    /// Writes the footer, fsyncs and renames the file over the target path.
    pub fn finish(self) -> Result<(), OutputError> {
        let TableWriter { writer, temp, path, .. } = self;
        let finish = || -> Result<(), OutputError> {
            let file = writer.into_inner()?;
            temp.persist(file)?;
            Ok(())
        };
        finish().map_err(|e| e.at(path))
    }
}
