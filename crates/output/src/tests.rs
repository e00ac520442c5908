//! Round trips through real Parquet files: every column type, streaming, metadata in both
//! copies, atomicity and bit-exactness.

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::sync::Arc;

use arrow_array::{ArrayRef, Int32Array, LargeStringArray, RecordBatch, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::{ARROW_SCHEMA_META_KEY, ArrowWriter, parquet_to_arrow_schema};
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};

use crate::atomic::tests::TestDir;
use crate::{
    Column, ColumnType, ErrorKind, Metadata, Table, TableWriter, read_metadata, read_table, schema,
    write_table,
};

fn meta() -> Metadata {
    Metadata {
        version: "0.1.0".into(),
        scenario: "[model]\nvehicles = 20\nring = 141.0\n".into(),
        seed: 42,
        replicas: 8,
        shard: "0/1".into(),
        extra: BTreeMap::from([("phcf.note".into(), "test".into())]),
    }
}

fn every_type() -> Table {
    Table::new()
        .with("f", Column::F64(vec![1.5, -2.25, 0.0]))
        .with("o", Column::OptF64(vec![None, Some(3.0), None]))
        .with("u64", Column::U64(vec![0, u64::MAX, 7]))
        .with("u32", Column::U32(vec![u32::MAX, 0, 1]))
        .with("s", Column::Utf8(vec!["mean_speed".into(), String::new(), "é ✓".into()]))
        .with("os", Column::OptUtf8(vec![Some("exact".into()), None, Some(String::new())]))
}

fn trajectories(replica: u64, rows: usize) -> Table {
    Table::new()
        .with("replica", Column::U64(vec![replica; rows]))
        .with("t", Column::F64((0..rows).map(|i| i as f64 * 0.1).collect()))
        .with("vehicle", Column::U32((0..rows as u32).collect()))
        .with("position", Column::F64((0..rows).map(|i| (i as f64).sqrt()).collect()))
        .with("speed", Column::F64((0..rows).map(|i| 1.0 / (1.0 + i as f64)).collect()))
}

/// Appends `b`'s rows to `a`'s (same schema).
fn concat(mut a: Table, b: &Table) -> Table {
    for ((_, x), (_, y)) in a.columns.iter_mut().zip(&b.columns) {
        match (x, y) {
            (Column::U64(x), Column::U64(y)) => x.extend(y),
            (Column::U32(x), Column::U32(y)) => x.extend(y),
            (Column::F64(x), Column::F64(y)) => x.extend(y),
            _ => unreachable!("trajectories have no other column types"),
        }
    }
    a
}

#[test]
fn every_column_type_round_trips_with_nulls() {
    let dir = TestDir::new("types");
    let path = dir.0.join("t.parquet");
    write_table(&path, &every_type(), &meta()).unwrap();
    let (back, kv) = read_table(&path).unwrap();
    assert_eq!(back, every_type());
    assert_eq!(kv, meta().to_map());
    assert_eq!(Metadata::from_map(&kv).unwrap(), meta());
    assert_eq!(dir.entries(), ["t.parquet"]);
}

#[test]
fn an_empty_table_round_trips_with_its_types() {
    let dir = TestDir::new("empty");
    let path = dir.0.join("t.parquet");
    let empty = Table {
        columns: schema::HISTOGRAMS
            .iter()
            .map(|(n, t)| (n.to_string(), Column::empty(*t)))
            .collect(),
    };
    write_table(&path, &empty, &meta()).unwrap();
    let (back, kv) = read_table(&path).unwrap();
    back.check(schema::HISTOGRAMS).unwrap();
    assert_eq!(back.num_rows(), 0);
    assert_eq!(kv, meta().to_map());
}

#[test]
fn a_table_with_no_columns_is_refused() {
    let dir = TestDir::new("nocols");
    let e = write_table(&dir.0.join("t.parquet"), &Table::new(), &meta()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Schema);
    assert!(dir.entries().is_empty());
}

#[test]
fn streamed_batches_concatenate() {
    let dir = TestDir::new("stream");
    let path = dir.0.join(schema::TRAJECTORIES_FILE);
    let batches = [trajectories(0, 1000), trajectories(1, 0), trajectories(2, 2345)];
    let mut w = TableWriter::create(&path, schema::TRAJECTORIES, &meta()).unwrap();
    for b in &batches {
        w.write_batch(b).unwrap();
    }
    assert!(!path.exists(), "the target appears only at finish");
    w.finish().unwrap();
    let (back, kv) = read_table(&path).unwrap();
    let expected = batches.iter().skip(1).fold(batches[0].clone(), concat);
    assert_eq!(back, expected);
    assert_eq!(kv, meta().to_map());
    assert_eq!(dir.entries(), [schema::TRAJECTORIES_FILE]);
}

#[test]
fn a_refused_batch_leaves_the_writer_usable() {
    let dir = TestDir::new("refused");
    let path = dir.0.join("t.parquet");
    let mut w = TableWriter::create(&path, schema::TRAJECTORIES, &meta()).unwrap();
    w.write_batch(&trajectories(0, 10)).unwrap();
    let e = w.write_batch(&every_type()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Schema);
    assert_eq!(e.path(), Some(path.as_path()));
    let mut ragged = trajectories(1, 10);
    ragged.columns[3].1 = Column::F64(vec![0.0; 9]);
    assert_eq!(w.write_batch(&ragged).unwrap_err().kind(), ErrorKind::Schema);
    w.write_batch(&trajectories(2, 5)).unwrap();
    w.finish().unwrap();
    assert_eq!(read_table(&path).unwrap().0, concat(trajectories(0, 10), &trajectories(2, 5)));
}

#[test]
fn metadata_is_in_the_file_footer_and_in_the_arrow_schema() {
    let dir = TestDir::new("meta");
    let path = dir.0.join("t.parquet");
    write_table(&path, &every_type(), &meta()).unwrap();
    let expected = meta().to_map();

    // The file's copy, read from the footer with the low-level reader (Polars reads this one).
    let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
    let kv = reader.metadata().file_metadata().key_value_metadata().unwrap().clone();
    let file_copy: BTreeMap<String, String> = kv
        .iter()
        .filter(|kv| kv.key != ARROW_SCHEMA_META_KEY)
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap()))
        .collect();
    assert_eq!(file_copy, expected);

    // The Arrow schema's copy (pyarrow reads this one). The builder's schema merges the file's
    // key-value metadata into it, so decode the embedded `ARROW:schema` entry alone too.
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(&path).unwrap()).unwrap();
    let merged: BTreeMap<String, String> =
        builder.schema().metadata().clone().into_iter().collect();
    assert_eq!(merged, expected);
    let arrow_only: Vec<_> = kv.into_iter().filter(|kv| kv.key == ARROW_SCHEMA_META_KEY).collect();
    assert_eq!(arrow_only.len(), 1);
    let embedded = parquet_to_arrow_schema(
        builder.metadata().file_metadata().schema_descr(),
        Some(&arrow_only),
    )
    .unwrap();
    let embedded: BTreeMap<String, String> = embedded.metadata().clone().into_iter().collect();
    assert_eq!(embedded, expected);

    assert_eq!(read_metadata(&path).unwrap(), expected);
}

#[test]
fn columns_have_the_design_types_nullability_and_zstd() {
    let dir = TestDir::new("types-on-disk");
    let path = dir.0.join("t.parquet");
    write_table(&path, &every_type(), &meta()).unwrap();
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(&path).unwrap()).unwrap();
    let fields: Vec<(String, DataType, bool)> = builder
        .schema()
        .fields()
        .iter()
        .map(|f| (f.name().clone(), f.data_type().clone(), f.is_nullable()))
        .collect();
    assert_eq!(
        fields,
        [
            ("f".into(), DataType::Float64, false),
            ("o".into(), DataType::Float64, true),
            ("u64".into(), DataType::UInt64, false),
            ("u32".into(), DataType::UInt32, false),
            ("s".into(), DataType::Utf8, false),
            ("os".into(), DataType::Utf8, true),
        ]
    );
    for col in builder.metadata().row_group(0).columns() {
        assert!(matches!(col.compression(), Compression::ZSTD(_)), "{:?}", col.compression());
    }
}

#[test]
fn f64_round_trips_bit_for_bit() {
    let specials = [
        0.0,
        -0.0,
        f64::from_bits(1),                      // smallest subnormal
        -f64::from_bits(0x000f_ffff_ffff_ffff), // largest subnormal, negated
        f64::MIN_POSITIVE,
        f64::MIN_POSITIVE / 3.0,
        f64::MAX,
        f64::MIN,
        1e300,
        -1e-300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        f64::from_bits(0x7ff0_0000_0000_0001), // signalling NaN payload
        f64::from_bits(0xfff8_dead_beef_0001), // negative quiet NaN with payload
        std::f64::consts::PI,
        0.1 + 0.2,
    ];
    // Repeat the values so that the dictionary encoding (keyed by value) is exercised.
    let values: Vec<f64> = (0..10).flat_map(|_| specials).collect();
    let opt: Vec<Option<f64>> =
        values.iter().enumerate().map(|(i, &x)| (i % 3 != 0).then_some(x)).collect();
    let table = Table::new().with("x", Column::F64(values)).with("y", Column::OptF64(opt));
    let dir = TestDir::new("bits");
    let path = dir.0.join("t.parquet");
    write_table(&path, &table, &meta()).unwrap();
    let (back, _) = read_table(&path).unwrap();
    let bits = |t: &Table| -> (Vec<u64>, Vec<Option<u64>>) {
        match (&t.columns[0].1, &t.columns[1].1) {
            (Column::F64(x), Column::OptF64(y)) => (
                x.iter().map(|v| v.to_bits()).collect(),
                y.iter().map(|v| v.map(f64::to_bits)).collect(),
            ),
            other => panic!("unexpected columns {other:?}"),
        }
    };
    assert_eq!(bits(&back), bits(&table));
}

#[test]
fn a_ragged_table_leaves_no_file_and_keeps_the_old_one() {
    let dir = TestDir::new("ragged");
    let path = dir.0.join("t.parquet");
    let mut ragged = every_type();
    ragged.columns[2].1 = Column::U64(vec![1, 2]);
    let e = write_table(&path, &ragged, &meta()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Schema);
    assert!(e.to_string().starts_with(&path.display().to_string()), "{e}");
    assert!(e.to_string().contains("column `u64` has 2 rows"), "{e}");
    assert!(dir.entries().is_empty());

    let good = trajectories(0, 3);
    write_table(&path, &good, &meta()).unwrap();
    assert!(write_table(&path, &ragged, &meta()).is_err());
    assert_eq!(dir.entries(), ["t.parquet"]);
    assert_eq!(read_table(&path).unwrap().0, good);

    // Replaced on success.
    write_table(&path, &every_type(), &meta()).unwrap();
    assert_eq!(read_table(&path).unwrap().0, every_type());
    assert_eq!(dir.entries(), ["t.parquet"]);
}

#[test]
fn a_missing_directory_fails_and_creates_nothing() {
    let dir = TestDir::new("nodir");
    let path = dir.0.join("missing").join("t.parquet");
    let e = write_table(&path, &every_type(), &meta()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io);
    assert_eq!(e.path(), Some(path.as_path()));
    assert!(dir.entries().is_empty());
}

#[test]
fn a_dropped_writer_leaves_no_file_and_keeps_the_old_one() {
    let dir = TestDir::new("drop");
    let path = dir.0.join("t.parquet");
    write_table(&path, &every_type(), &meta()).unwrap();
    let mut w = TableWriter::create(&path, schema::TRAJECTORIES, &meta()).unwrap();
    w.write_batch(&trajectories(0, 100)).unwrap();
    assert_eq!(dir.entries().len(), 2, "the temporary file sits beside the target");
    assert!(dir.entries()[0].starts_with(".t.parquet.tmp-"), "{:?}", dir.entries());
    drop(w);
    assert_eq!(dir.entries(), ["t.parquet"]);
    assert_eq!(read_table(&path).unwrap().0, every_type());
}

#[test]
fn reading_names_the_path() {
    let dir = TestDir::new("read-errors");
    let missing = dir.0.join("none.parquet");
    let e = read_table(&missing).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io);
    assert!(e.to_string().starts_with(&missing.display().to_string()), "{e}");

    let junk = dir.0.join("junk.parquet");
    fs::write(&junk, b"not a parquet file at all").unwrap();
    let e = read_metadata(&junk).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Format);
    assert_eq!(e.path(), Some(junk.as_path()));
}

/// Writes `columns` with the plain Arrow writer and small row groups, as another tool might.
fn write_foreign(path: &std::path::Path, columns: Vec<(Field, ArrayRef)>) {
    let (fields, arrays): (Vec<Field>, Vec<ArrayRef>) = columns.into_iter().unzip();
    let schema = Arc::new(Schema::new(fields));
    let props = WriterProperties::builder().set_max_row_group_row_count(Some(2)).build();
    let mut w =
        ArrowWriter::try_new(File::create(path).unwrap(), schema.clone(), Some(props)).unwrap();
    w.write(&RecordBatch::try_new(schema, arrays).unwrap()).unwrap();
    w.close().unwrap();
}

#[test]
fn foreign_files_read_across_row_groups() {
    let dir = TestDir::new("foreign");
    let path = dir.0.join("f.parquet");
    write_foreign(
        &path,
        vec![
            (Field::new("n", DataType::UInt64, true), Arc::new(UInt64Array::from(vec![1, 2, 3]))),
            (
                Field::new("s", DataType::LargeUtf8, true),
                Arc::new(LargeStringArray::from(vec!["a", "b", "c"])),
            ),
        ],
    );
    let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
    assert_eq!(reader.metadata().num_row_groups(), 2);
    let (t, kv) = read_table(&path).unwrap();
    assert_eq!(
        t,
        Table::new()
            .with("n", Column::U64(vec![1, 2, 3]))
            .with("s", Column::OptUtf8(vec![Some("a".into()), Some("b".into()), Some("c".into())]))
    );
    assert!(kv.is_empty());
    assert_eq!(Metadata::from_map(&kv).unwrap_err().kind(), ErrorKind::Metadata);
}

#[test]
fn unsupported_types_and_nulls_are_refused() {
    let dir = TestDir::new("unsupported");
    let int32 = dir.0.join("i.parquet");
    write_foreign(
        &int32,
        vec![(Field::new("i", DataType::Int32, false), Arc::new(Int32Array::from(vec![1])))],
    );
    let e = read_table(&int32).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Schema);
    assert!(e.to_string().contains("column `i`"), "{e}");

    let nulls = dir.0.join("n.parquet");
    write_foreign(
        &nulls,
        vec![(
            Field::new("n", DataType::UInt64, true),
            Arc::new(UInt64Array::from(vec![Some(1), None, Some(3)])),
        )],
    );
    let e = read_table(&nulls).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Schema);
    assert!(e.to_string().contains("1 nulls in a u64 column"), "{e}");
}

#[test]
fn the_design_schemas_are_distinct_and_cover_their_columns() {
    for s in [
        schema::TIMESERIES,
        schema::SUMMARY,
        schema::HISTOGRAMS,
        schema::TRAJECTORIES,
        schema::REPLICAS,
    ] {
        let names: std::collections::BTreeSet<&str> = s.iter().map(|(n, _)| *n).collect();
        assert_eq!(names.len(), s.len());
    }
    assert_eq!(schema::TRAJECTORIES[2], ("vehicle", ColumnType::U32));
    assert_eq!(schema::SUMMARY[3], ("theory", ColumnType::OptF64));
}

/// A study's folder: `runs/<name>` by default; a file refused; a run's result refused only by
/// a study that writes its own summary.parquet; each refusal names `--out`.
#[test]
fn a_study_folder_refuses_a_file_and_a_runs_summary() {
    use crate::work::study_folder;
    let dir = TestDir::new("study-folder");
    assert_eq!(study_folder(None, "x-rare", true).unwrap(), std::path::Path::new("runs/x-rare"));
    let file = dir.0.join("file");
    fs::write(&file, b"").unwrap();
    for summary in [false, true] {
        let e = study_folder(Some(file.clone()), "", summary).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Refused);
        assert!(e.to_string().ends_with("is a file, not a folder"), "{e}");
    }
    let run = dir.0.join("run");
    fs::create_dir_all(&run).unwrap();
    fs::write(run.join(schema::TIMESERIES_FILE), b"").unwrap();
    assert_eq!(study_folder(Some(run.clone()), "", false).unwrap(), run);
    let e = study_folder(Some(run.clone()), "", true).unwrap_err();
    assert!(e.to_string().starts_with(&format!("--out {}: holds the result", run.display())));
}
