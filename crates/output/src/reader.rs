//! Reading Parquet files back into [`Table`]s, and their key-value metadata.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;

use parquet::arrow::ARROW_SCHEMA_META_KEY;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::{Column, OutputError, Table, convert};

/// Reads every row group of the Parquet file `path` into one table, with the file's key-value
/// metadata (see [`read_metadata`]).
///
/// Float64 columns read as [`Column::OptF64`] if the field is nullable, [`Column::F64`] if not;
/// the string types likewise as [`Column::OptUtf8`] or [`Column::Utf8`]; UInt64 and UInt32
/// read as their non-null columns and must hold no null.
/// Other Arrow types are refused.
pub fn read_table(path: &Path) -> Result<(Table, BTreeMap<String, String>), OutputError> {
    read_inner(path).map_err(|e| e.at(path))
}

fn read_inner(path: &Path) -> Result<(Table, BTreeMap<String, String>), OutputError> {
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path)?)?;
    let meta = metadata_of(&builder);
    let mut columns = builder
        .schema()
        .fields()
        .iter()
        .map(|f| Ok((f.name().clone(), Column::empty(convert::column_type(f)?))))
        .collect::<Result<Vec<_>, OutputError>>()?;
    for batch in builder.build()? {
        let batch = batch?;
        for ((name, column), array) in columns.iter_mut().zip(batch.columns()) {
            convert::append(column, name, array.as_ref())?;
        }
    }
    Ok((Table { columns }, meta))
}

/// Reads the key-value metadata of the Parquet file `path` from its footer alone.
///
/// This is the file-level key-value metadata, with keys found only in the Arrow schema's
/// copy added (so a file written by a tool that fills only one copy still reads); the
/// encoded Arrow schema itself (`ARROW:schema`) is left out.
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, String>, OutputError> {
    let inner = || -> Result<_, OutputError> {
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path)?)?;
        Ok(metadata_of(&builder))
    };
    inner().map_err(|e| e.at(path))
}

fn metadata_of(builder: &ParquetRecordBatchReaderBuilder<File>) -> BTreeMap<String, String> {
    let mut map: BTreeMap<String, String> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .filter(|kv| kv.key != ARROW_SCHEMA_META_KEY)
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    for (k, v) in builder.schema().metadata() {
        map.entry(k.clone()).or_insert_with(|| v.clone());
    }
    map
}
