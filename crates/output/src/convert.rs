//! Conversion between [`Column`]s and Arrow arrays and fields.

use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use arrow_array::{Array, ArrayRef, Float64Array, StringArray, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field};

use crate::{Column, ColumnType, OutputError};

/// The Arrow field of a column: Float64, UInt64, UInt32 or Utf8, nullable only for
/// [`ColumnType::OptF64`] and [`ColumnType::OptUtf8`].
pub(crate) fn field(name: &str, ty: ColumnType) -> Field {
    let data_type = match ty {
        ColumnType::F64 | ColumnType::OptF64 => DataType::Float64,
        ColumnType::U64 => DataType::UInt64,
        ColumnType::U32 => DataType::UInt32,
        ColumnType::Utf8 | ColumnType::OptUtf8 => DataType::Utf8,
    };
    Field::new(name, data_type, ty.is_nullable())
}

/// The column type that holds `field`: nullable Float64 reads as [`ColumnType::OptF64`],
/// nullable strings as [`ColumnType::OptUtf8`]; other types read as their non-null column
/// whatever the field's nullability (nulls in them are refused by [`append`]). Utf8, LargeUtf8
/// and Utf8View all read as strings, since other writers (Polars) choose the latter two.
pub(crate) fn column_type(field: &Field) -> Result<ColumnType, OutputError> {
    Ok(match field.data_type() {
        DataType::Float64 if field.is_nullable() => ColumnType::OptF64,
        DataType::Float64 => ColumnType::F64,
        DataType::UInt64 => ColumnType::U64,
        DataType::UInt32 => ColumnType::U32,
        DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View if field.is_nullable() => {
            ColumnType::OptUtf8
        }
        DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View => ColumnType::Utf8,
        other => {
            return Err(OutputError::UnsupportedColumn {
                column: field.name().clone(),
                detail: format!("Arrow type {other} has no column type"),
            });
        }
    })
}

/// The Arrow array holding a copy of `column`'s values.
pub(crate) fn to_array(column: &Column) -> ArrayRef {
    match column {
        Column::F64(v) => Arc::new(Float64Array::from(v.clone())),
        Column::OptF64(v) => Arc::new(Float64Array::from(v.clone())),
        Column::U64(v) => Arc::new(UInt64Array::from(v.clone())),
        Column::U32(v) => Arc::new(UInt32Array::from(v.clone())),
        Column::Utf8(v) => Arc::new(StringArray::from_iter_values(v)),
        Column::OptUtf8(v) => Arc::new(StringArray::from_iter(v.iter().map(Option::as_deref))),
    }
}

/// Appends the values of `array` (column `name`) to `column`, whose type came from
/// [`column_type`] of the same field.
pub(crate) fn append(
    column: &mut Column,
    name: &str,
    array: &dyn Array,
) -> Result<(), OutputError> {
    let refuse = |detail: String| OutputError::UnsupportedColumn { column: name.into(), detail };
    if !matches!(column, Column::OptF64(_) | Column::OptUtf8(_)) && array.null_count() > 0 {
        return Err(refuse(format!(
            "{} nulls in a {} column, which has no null",
            array.null_count(),
            column.column_type()
        )));
    }
    let mismatch = || refuse(format!("Arrow type {} within the file changed", array.data_type()));
    match column {
        Column::F64(v) => v.extend_from_slice(
            array.as_primitive_opt::<Float64Type>().ok_or_else(mismatch)?.values(),
        ),
        Column::OptF64(v) => {
            v.extend(array.as_primitive_opt::<Float64Type>().ok_or_else(mismatch)?.iter())
        }
        Column::U64(v) => v.extend_from_slice(
            array.as_primitive_opt::<UInt64Type>().ok_or_else(mismatch)?.values(),
        ),
        Column::U32(v) => v.extend_from_slice(
            array.as_primitive_opt::<UInt32Type>().ok_or_else(mismatch)?.values(),
        ),
        Column::Utf8(v) => {
            // Null-free (checked above), so every slot is a value.
            v.extend(
                strings(array).ok_or_else(mismatch)?.map(|s| s.unwrap_or_default().to_owned()),
            );
        }
        Column::OptUtf8(v) => {
            v.extend(strings(array).ok_or_else(mismatch)?.map(|s| s.map(str::to_owned)))
        }
    }
    Ok(())
}

/// The slots of a string array of any of the three Arrow string types.
fn strings(array: &dyn Array) -> Option<Box<dyn Iterator<Item = Option<&str>> + '_>> {
    Some(match array.data_type() {
        DataType::Utf8 => Box::new(array.as_string::<i32>().iter()),
        DataType::LargeUtf8 => Box::new(array.as_string::<i64>().iter()),
        DataType::Utf8View => Box::new(array.as_string_view().iter()),
        _ => return None,
    })
}
