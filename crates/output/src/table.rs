//! The generic columnar table: named, typed columns of equal length.

use std::fmt;

use crate::OutputError;

/// The type of a column, as stored in Parquet: Float64, UInt64, UInt32 or Utf8.
///
/// Every type but [`ColumnType::OptF64`] and [`ColumnType::OptUtf8`] is written as a
/// non-nullable field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ColumnType {
    /// `f64`, non-nullable Float64.
    F64,
    /// `Option<f64>`, nullable Float64 (`None` is null).
    OptF64,
    /// `u64`, non-nullable UInt64.
    U64,
    /// `u32`, non-nullable UInt32.
    U32,
    /// `String`, non-nullable Utf8.
    Utf8,
    /// `Option<String>`, nullable Utf8 (`None` is null).
    OptUtf8,
}

impl ColumnType {
    /// Whether the column is written as a nullable field ([`ColumnType::OptF64`] and
    /// [`ColumnType::OptUtf8`]).
    pub fn is_nullable(self) -> bool {
        matches!(self, ColumnType::OptF64 | ColumnType::OptUtf8)
    }
}

impl fmt::Display for ColumnType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ColumnType::F64 => "f64",
            ColumnType::OptF64 => "f64 (nullable)",
            ColumnType::U64 => "u64",
            ColumnType::U32 => "u32",
            ColumnType::Utf8 => "utf8",
            ColumnType::OptUtf8 => "utf8 (nullable)",
        })
    }
}

/// One column's values.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Non-null 64-bit floats.
    F64(Vec<f64>),
    /// 64-bit floats, `None` for null.
    OptF64(Vec<Option<f64>>),
    /// Non-null unsigned 64-bit integers.
    U64(Vec<u64>),
    /// Non-null unsigned 32-bit integers.
    U32(Vec<u32>),
    /// Non-null UTF-8 strings.
    Utf8(Vec<String>),
    /// UTF-8 strings, `None` for null.
    OptUtf8(Vec<Option<String>>),
}

impl Column {
    /// The values at `rows`, in that order.
    pub fn select(&self, rows: impl Iterator<Item = usize> + Clone) -> Column {
        fn pick<T: Clone>(v: &[T], rows: impl Iterator<Item = usize>) -> Vec<T> {
            rows.map(|i| v[i].clone()).collect()
        }
        match self {
            Column::F64(v) => Column::F64(pick(v, rows)),
            Column::OptF64(v) => Column::OptF64(pick(v, rows)),
            Column::U64(v) => Column::U64(pick(v, rows)),
            Column::U32(v) => Column::U32(pick(v, rows)),
            Column::Utf8(v) => Column::Utf8(pick(v, rows)),
            Column::OptUtf8(v) => Column::OptUtf8(pick(v, rows)),
        }
    }

    /// An empty column of type `ty`.
    pub fn empty(ty: ColumnType) -> Column {
        match ty {
            ColumnType::F64 => Column::F64(Vec::new()),
            ColumnType::OptF64 => Column::OptF64(Vec::new()),
            ColumnType::U64 => Column::U64(Vec::new()),
            ColumnType::U32 => Column::U32(Vec::new()),
            ColumnType::Utf8 => Column::Utf8(Vec::new()),
            ColumnType::OptUtf8 => Column::OptUtf8(Vec::new()),
        }
    }

    /// The column's type.
    pub fn column_type(&self) -> ColumnType {
        match self {
            Column::F64(_) => ColumnType::F64,
            Column::OptF64(_) => ColumnType::OptF64,
            Column::U64(_) => ColumnType::U64,
            Column::U32(_) => ColumnType::U32,
            Column::Utf8(_) => ColumnType::Utf8,
            Column::OptUtf8(_) => ColumnType::OptUtf8,
        }
    }

    /// The number of values.
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::OptF64(v) => v.len(),
            Column::U64(v) => v.len(),
            Column::U32(v) => v.len(),
            Column::Utf8(v) => v.len(),
            Column::OptUtf8(v) => v.len(),
        }
    }

    /// Whether the column has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Appends the values at `rows` of `other`, a column of the same type.
    ///
    /// # Panics
    /// If `other` is of another type (check the tables' schemas first).
    pub(crate) fn extend_from(&mut self, other: &Column, rows: std::ops::Range<usize>) {
        match (self, other) {
            (Column::F64(a), Column::F64(b)) => a.extend_from_slice(&b[rows]),
            (Column::OptF64(a), Column::OptF64(b)) => a.extend_from_slice(&b[rows]),
            (Column::U64(a), Column::U64(b)) => a.extend_from_slice(&b[rows]),
            (Column::U32(a), Column::U32(b)) => a.extend_from_slice(&b[rows]),
            (Column::Utf8(a), Column::Utf8(b)) => a.extend_from_slice(&b[rows]),
            (Column::OptUtf8(a), Column::OptUtf8(b)) => a.extend_from_slice(&b[rows]),
            (a, b) => panic!("a {} column extended by a {} one", a.column_type(), b.column_type()),
        }
    }

    /// Removes every value, keeping the allocation.
    pub(crate) fn clear(&mut self) {
        match self {
            Column::F64(v) => v.clear(),
            Column::OptF64(v) => v.clear(),
            Column::U64(v) => v.clear(),
            Column::U32(v) => v.clear(),
            Column::Utf8(v) => v.clear(),
            Column::OptUtf8(v) => v.clear(),
        }
    }
}

/// A table: named columns, in order, all of the same length.
///
/// The fields are public, so the equal-length rule is checked where a table is written
/// ([`Table::check`], [`write_table`](crate::write_table),
/// [`TableWriter::write_batch`](crate::TableWriter::write_batch)).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// `(name, values)` in column order.
    pub columns: Vec<(String, Column)>,
}

impl Table {
    /// A table with no columns.
    pub fn new() -> Table {
        Table::default()
    }

    /// Appends a column, builder style.
    pub fn with(mut self, name: impl Into<String>, column: Column) -> Table {
        self.columns.push((name.into(), column));
        self
    }

    /// The number of rows: the first column's length (0 for a table with no columns).
    pub fn num_rows(&self) -> usize {
        self.columns.first().map_or(0, |(_, c)| c.len())
    }

    /// The column named `name`, if any.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }

    /// The table's schema: each column's name and type, in order.
    pub fn schema(&self) -> Vec<(&str, ColumnType)> {
        self.columns.iter().map(|(n, c)| (n.as_str(), c.column_type())).collect()
    }

    /// Checks that all columns have the same length.
    pub fn check_lengths(&self) -> Result<(), OutputError> {
        let expected = self.num_rows();
        for (name, column) in &self.columns {
            if column.len() != expected {
                return Err(OutputError::LengthMismatch {
                    column: name.clone(),
                    expected,
                    found: column.len(),
                });
            }
        }
        Ok(())
    }

    /// Checks that the table has exactly the columns of `schema` (same names, types and order)
    /// and that all columns have the same length.
    ///
    /// `schema` is typically one of the constants of [`schema`](crate::schema).
    pub fn check(&self, schema: &[(&str, ColumnType)]) -> Result<(), OutputError> {
        check_schema(&self.schema(), schema)?;
        self.check_lengths()
    }
}

/// Checks that `found` equals `expected`, naming the first difference.
pub(crate) fn check_schema(
    found: &[(&str, ColumnType)],
    expected: &[(&str, ColumnType)],
) -> Result<(), OutputError> {
    for (i, (f, e)) in found.iter().zip(expected).enumerate() {
        if f != e {
            return Err(OutputError::SchemaMismatch {
                detail: format!(
                    "column {i}: expected `{}: {}`, found `{}: {}`",
                    e.0, e.1, f.0, f.1
                ),
            });
        }
    }
    if found.len() != expected.len() {
        let names =
            |s: &[(&str, ColumnType)]| s.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ");
        return Err(OutputError::SchemaMismatch {
            detail: format!(
                "expected {} columns [{}], found {} [{}]",
                expected.len(),
                names(expected),
                found.len(),
                names(found)
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ErrorKind, schema};

    fn summary_row() -> Table {
        Table::new()
            .with("quantity", Column::Utf8(vec!["v".into()]))
            .with("estimate", Column::F64(vec![1.0]))
            .with("std_error", Column::F64(vec![0.1]))
            .with("theory", Column::OptF64(vec![None]))
            .with("z", Column::OptF64(vec![None]))
            .with("theory_kind", Column::OptUtf8(vec![None]))
    }

    #[test]
    fn check_accepts_the_matching_schema() {
        summary_row().check(schema::SUMMARY).unwrap();
        assert_eq!(summary_row().num_rows(), 1);
        assert_eq!(summary_row().column("estimate"), Some(&Column::F64(vec![1.0])));
    }

    #[test]
    fn check_names_the_first_wrong_column() {
        let mut t = summary_row();
        t.columns[2].1 = Column::U64(vec![1]);
        let e = t.check(schema::SUMMARY).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Schema);
        assert_eq!(
            e.to_string(),
            "schema mismatch: column 2: expected `std_error: f64`, found `std_error: u64`"
        );
    }

    #[test]
    fn check_refuses_missing_and_extra_columns() {
        let mut t = summary_row();
        t.columns.pop();
        assert!(t.check(schema::SUMMARY).unwrap_err().to_string().contains("expected 6 columns"));
        let t = summary_row().with("extra", Column::U32(vec![1]));
        assert!(t.check(schema::SUMMARY).is_err());
    }

    #[test]
    fn check_refuses_ragged_columns() {
        let mut t = summary_row();
        t.columns[4].1 = Column::OptF64(vec![None, Some(1.0)]);
        let e = t.check(schema::SUMMARY).unwrap_err();
        assert!(matches!(e, OutputError::LengthMismatch { expected: 1, found: 2, .. }));
    }
}
