//! A results folder read back whole (`uuvlmi campaign report`): every complete part file, its
//! columns whatever the job wrote (the files' schema says them, none is assumed), as typed
//! columns in the order of the first part, a column that only a later part has appended with
//! nulls before it.

use std::collections::HashSet;
use std::fs::File;
use std::path::{Path, PathBuf};

use parquet::basic::{LogicalType, Type as PhysicalType};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;
use parquet::schema::types::Type;

use super::results::{part_files, ColumnValues, ResultsError};

/// One column of a [`ResultsTable`]: its name and its values, one per row.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TableColumn {
    /// The column's name in the files.
    pub(crate) name: String,
    /// The values, one per row (`None`: null).
    pub(crate) values: ColumnValues,
}

/// Every row of a results folder's complete parts, column by column.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ResultsTable {
    /// The part files read, in order.
    pub(crate) parts: Vec<PathBuf>,
    /// The rows.
    pub(crate) rows: usize,
    /// The columns, in the order of the first part.
    pub(crate) columns: Vec<TableColumn>,
}

impl ResultsTable {
    /// The column named `name`.
    pub(crate) fn column(&self, name: &str) -> Option<&TableColumn> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// The columns' names, in order.
    pub(crate) fn names(&self) -> Vec<&str> {
        self.columns.iter().map(|c| c.name.as_str()).collect()
    }
}

/// The kind of a column's values, from its schema: doubles and floats are numbers, integers
/// (without a date or time annotation) integers, anything else is read as text (a `BOOLEAN`
/// column as `true` / `false`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Float,
    Int,
    Text,
}

fn kind_of(field: &Type) -> Kind {
    if !field.is_primitive() {
        return Kind::Text;
    }
    match field.get_physical_type() {
        PhysicalType::DOUBLE | PhysicalType::FLOAT => Kind::Float,
        PhysicalType::INT32 | PhysicalType::INT64 => match field.get_basic_info().logical_type_ref() {
            None | Some(LogicalType::Integer { .. }) => Kind::Int,
            Some(_) => Kind::Text,
        },
        _ => Kind::Text,
    }
}

fn empty(kind: Kind, rows: usize) -> ColumnValues {
    match kind {
        Kind::Float => ColumnValues::Float(vec![None; rows]),
        Kind::Int => ColumnValues::Int(vec![None; rows]),
        Kind::Text => ColumnValues::Text(vec![None; rows]),
    }
}

fn kind_of_values(values: &ColumnValues) -> Kind {
    match values {
        ColumnValues::Float(_) => Kind::Float,
        ColumnValues::Int(_) => Kind::Int,
        // Never built here (`kind_of` reads a BOOLEAN column as text), named for completeness.
        ColumnValues::Bool(_) | ColumnValues::Text(_) => Kind::Text,
    }
}

fn kind_word(kind: Kind) -> &'static str {
    match kind {
        Kind::Float => "a floating-point column",
        Kind::Int => "an integer column",
        Kind::Text => "a text column",
    }
}

/// Appends `field` to `values`; `None` when the value is not of the column's kind.
fn push(values: &mut ColumnValues, field: &Field) -> Option<()> {
    match values {
        ColumnValues::Float(v) => v.push(match field {
            Field::Null => None,
            Field::Double(x) => Some(*x),
            Field::Float(x) => Some(f64::from(*x)),
            Field::Float16(x) => Some(f64::from(*x)),
            _ => return None,
        }),
        ColumnValues::Int(v) => v.push(match field {
            Field::Null => None,
            Field::Byte(x) => Some(i64::from(*x)),
            Field::Short(x) => Some(i64::from(*x)),
            Field::Int(x) => Some(i64::from(*x)),
            Field::Long(x) => Some(*x),
            Field::UByte(x) => Some(i64::from(*x)),
            Field::UShort(x) => Some(i64::from(*x)),
            Field::UInt(x) => Some(i64::from(*x)),
            Field::ULong(x) => Some(i64::try_from(*x).ok()?),
            _ => return None,
        }),
        ColumnValues::Bool(v) => v.push(match field {
            Field::Null => None,
            Field::Bool(b) => Some(*b),
            _ => return None,
        }),
        ColumnValues::Text(v) => v.push(match field {
            Field::Null => None,
            Field::Str(s) => Some(s.clone()),
            other => Some(other.to_string()),
        }),
    }
    Some(())
}

fn len(values: &ColumnValues) -> usize {
    match values {
        ColumnValues::Float(v) => v.len(),
        ColumnValues::Int(v) => v.len(),
        ColumnValues::Bool(v) => v.len(),
        ColumnValues::Text(v) => v.len(),
    }
}

fn parquet_error(path: &Path, message: impl Into<String>) -> ResultsError {
    ResultsError::Parquet { path: path.display().to_string(), message: message.into() }
}

/// Reads one part into `table` (its columns matched to the table's by name).
fn read_part(path: &Path, table: &mut ResultsTable) -> Result<(), ResultsError> {
    let file = File::open(path).map_err(|source| ResultsError::Io { path: path.display().to_string(), source })?;
    let reader = SerializedFileReader::new(file).map_err(|e| parquet_error(path, e.to_string()))?;
    let schema = reader.metadata().file_metadata().schema_descr_ptr();
    // Where each of the part's top-level fields goes in the table.
    let mut at = Vec::new();
    let mut seen = HashSet::new();
    for field in schema.root_schema().get_fields() {
        let name = field.name().to_string();
        if !seen.insert(name.clone()) {
            return Err(parquet_error(path, format!("column `{name}` appears twice")));
        }
        let kind = kind_of(field);
        let index = match table.columns.iter().position(|c| c.name == name) {
            Some(i) => {
                let had = kind_of_values(&table.columns[i].values);
                if had != kind {
                    let first = table.parts.first().map_or_else(String::new, |p| p.display().to_string());
                    return Err(parquet_error(
                        path,
                        format!("column `{name}` is {} here and {} in {first}", kind_word(kind), kind_word(had)),
                    ));
                }
                i
            }
            None => {
                table.columns.push(TableColumn { name, values: empty(kind, table.rows) });
                table.columns.len() - 1
            }
        };
        at.push(index);
    }
    for row in reader.get_row_iter(None).map_err(|e| parquet_error(path, e.to_string()))? {
        let row = row.map_err(|e| parquet_error(path, e.to_string()))?;
        let fields: Vec<&Field> = row.get_column_iter().map(|(_, f)| f).collect();
        if fields.len() != at.len() {
            return Err(parquet_error(path, format!("a row of {} values in a schema of {} columns", fields.len(), at.len())));
        }
        for (&index, field) in at.iter().zip(fields) {
            let column = &mut table.columns[index];
            if push(&mut column.values, field).is_none() {
                return Err(parquet_error(path, format!("column `{}`: the value {field} is not of its type", column.name)));
            }
        }
        table.rows += 1;
    }
    // The table's columns that this part does not have: nulls for its rows.
    for column in &mut table.columns {
        let missing = table.rows - len(&column.values);
        let filler = empty(kind_of_values(&column.values), missing);
        match (&mut column.values, filler) {
            (ColumnValues::Float(v), ColumnValues::Float(f)) => v.extend(f),
            (ColumnValues::Int(v), ColumnValues::Int(f)) => v.extend(f),
            (ColumnValues::Text(v), ColumnValues::Text(f)) => v.extend(f),
            _ => {}
        }
    }
    Ok(())
}

/// Every complete part (`part-*.parquet`, never a temporary file) of `dir`, in order. A part
/// that does not read is an error naming it, and so is one that panics the Parquet reader (a
/// damaged file must not end the process).
pub(crate) fn read_table(dir: &Path) -> Result<ResultsTable, ResultsError> {
    let parts = part_files(dir)?;
    let mut table = ResultsTable { parts: Vec::new(), rows: 0, columns: Vec::new() };
    for path in parts {
        let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_part(&path, &mut table)));
        match read {
            Ok(result) => result?,
            Err(_) => return Err(parquet_error(&path, "not a readable Parquet file (the reader failed on it)")),
        }
        table.parts.push(path);
    }
    Ok(table)
}
