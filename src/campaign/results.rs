//! A campaign's results folder: Parquet part files of typed columns, each written under a
//! temporary name and renamed when complete, so a file named `part-*.parquet` is always whole
//! (docs/campaigns.md#resuming).

use std::collections::BTreeSet;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use parquet::basic::{LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::record::Field;
use parquet::schema::types::Type;

/// Why a results folder could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// A file or folder operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A Parquet file could not be written or read (a file named `part-*.parquet` that does not
    /// read was not written by a campaign, since those are renamed only when complete).
    #[error("{path}: {message}")]
    Parquet {
        /// The file.
        path: String,
        /// The Parquet library's error.
        message: String,
    },
}

/// The values of one column, one per row (`None`: null).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ColumnValues {
    /// A `DOUBLE` column.
    Float(Vec<Option<f64>>),
    /// An `INT64` column.
    Int(Vec<Option<i64>>),
    /// A `BOOLEAN` column.
    Bool(Vec<Option<bool>>),
    /// A UTF-8 `BYTE_ARRAY` column.
    Text(Vec<Option<String>>),
}

impl ColumnValues {
    fn len(&self) -> usize {
        match self {
            ColumnValues::Float(v) => v.len(),
            ColumnValues::Int(v) => v.len(),
            ColumnValues::Bool(v) => v.len(),
            ColumnValues::Text(v) => v.len(),
        }
    }

    fn is_required(&self) -> bool {
        match self {
            ColumnValues::Float(v) => v.iter().all(Option::is_some),
            ColumnValues::Int(v) => v.iter().all(Option::is_some),
            ColumnValues::Bool(v) => v.iter().all(Option::is_some),
            ColumnValues::Text(v) => v.iter().all(Option::is_some),
        }
    }
}

/// One column: its name, whether it may hold nulls (the schema's `OPTIONAL`), its values.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ResultColumn {
    /// The column's name.
    pub(crate) name: &'static str,
    /// `OPTIONAL` in the schema (else `REQUIRED`, and every value is present).
    pub(crate) nullable: bool,
    /// The values.
    pub(crate) values: ColumnValues,
}

fn parquet_error(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> ResultsError + '_ {
    move |e| ResultsError::Parquet { path: path.display().to_string(), message: e.to_string() }
}

fn io_error(path: &Path) -> impl Fn(std::io::Error) -> ResultsError + '_ {
    move |source| ResultsError::Io { path: path.display().to_string(), source }
}

/// The name of part `number`.
fn part_name(number: usize) -> String {
    format!("part-{number:06}.parquet")
}

/// A folder's part files (number, path), sorted, and the temporary files an interrupted write left.
struct Scan {
    parts: Vec<(usize, PathBuf)>,
    temporary: Vec<PathBuf>,
}

/// The part files of `dir`, by number, and the temporary files an interrupted write left.
fn scan(dir: &Path) -> Result<Scan, ResultsError> {
    let mut parts = Vec::new();
    let mut temporary = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io_error(dir))? {
        let path = entry.map_err(io_error(dir))?.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else { continue };
        if name.starts_with(".part-") && name.ends_with(".tmp") {
            temporary.push(path);
        } else if let Some(number) = name.strip_prefix("part-").and_then(|r| r.strip_suffix(".parquet")) {
            if let Ok(number) = number.parse::<usize>() {
                parts.push((number, path));
            }
        }
    }
    parts.sort();
    Ok(Scan { parts, temporary })
}

/// The complete part files of `dir`, in order.
pub(crate) fn part_files(dir: &Path) -> Result<Vec<PathBuf>, ResultsError> {
    Ok(scan(dir)?.parts.into_iter().map(|(_, p)| p).collect())
}

/// Removes what an interrupted write left (temporary files, never a complete part) and returns
/// the number of the next part.
pub(crate) fn prepare(dir: &Path) -> Result<usize, ResultsError> {
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let Scan { parts, temporary } = scan(dir)?;
    for t in temporary {
        std::fs::remove_file(&t).map_err(io_error(&t))?;
    }
    Ok(parts.last().map_or(0, |(n, _)| n + 1))
}

/// The values of the text column `column` in every part file of `dir` (a campaign's finished
/// keys).
pub(crate) fn read_text_column(dir: &Path, column: &str) -> Result<BTreeSet<String>, ResultsError> {
    let mut out = BTreeSet::new();
    for path in part_files(dir)? {
        let file = File::open(&path).map_err(io_error(&path))?;
        let reader = SerializedFileReader::new(file).map_err(parquet_error(&path))?;
        let schema = reader.metadata().file_metadata().schema_descr_ptr();
        let Some(at) = schema.columns().iter().position(|c| c.name() == column) else {
            return Err(ResultsError::Parquet { path: path.display().to_string(), message: format!("no column `{column}`") });
        };
        let projection = schema.root_schema().get_fields()[at].clone();
        let projection =
            Type::group_type_builder(schema.root_schema().name()).with_fields(vec![projection]).build().map_err(parquet_error(&path))?;
        for row in reader.get_row_iter(Some(projection)).map_err(parquet_error(&path))? {
            let row = row.map_err(parquet_error(&path))?;
            if let Some((_, Field::Str(s))) = row.get_column_iter().next() {
                out.insert(s.clone());
            }
        }
    }
    Ok(out)
}

fn schema_of(columns: &[ResultColumn], path: &Path) -> Result<Arc<Type>, ResultsError> {
    let mut fields = Vec::new();
    for c in columns {
        let repetition = if c.nullable { Repetition::OPTIONAL } else { Repetition::REQUIRED };
        let builder = match c.values {
            ColumnValues::Float(_) => Type::primitive_type_builder(c.name, PhysicalType::DOUBLE),
            ColumnValues::Int(_) => Type::primitive_type_builder(c.name, PhysicalType::INT64),
            ColumnValues::Bool(_) => Type::primitive_type_builder(c.name, PhysicalType::BOOLEAN),
            ColumnValues::Text(_) => {
                Type::primitive_type_builder(c.name, PhysicalType::BYTE_ARRAY).with_logical_type(Some(LogicalType::String))
            }
        };
        fields.push(Arc::new(builder.with_repetition(repetition).build().map_err(parquet_error(path))?));
    }
    Ok(Arc::new(Type::group_type_builder("campaign").with_fields(fields).build().map_err(parquet_error(path))?))
}

/// The definition levels and present values of a column (`None` for a required column).
fn levels<T: Clone>(values: &[Option<T>], nullable: bool) -> (Vec<T>, Option<Vec<i16>>) {
    let present = values.iter().flatten().cloned().collect();
    let defs = nullable.then(|| values.iter().map(|v| i16::from(v.is_some())).collect());
    (present, defs)
}

/// Writes `columns` (all of one length, at least one row) as part `number` of `dir`: to a
/// temporary file, flushed to disk, then renamed, so the part is either absent or complete.
pub(crate) fn write_part(dir: &Path, number: usize, columns: &[ResultColumn]) -> Result<PathBuf, ResultsError> {
    let final_path = dir.join(part_name(number));
    let temporary = dir.join(format!(".{}.tmp", part_name(number)));
    let rows = columns.first().map_or(0, |c| c.values.len());
    if let Some(c) = columns.iter().find(|c| c.values.len() != rows || (!c.nullable && !c.values.is_required())) {
        let message = format!("column `{}` has {} values or nulls in a required column ({rows} rows)", c.name, c.values.len());
        return Err(ResultsError::Parquet { path: final_path.display().to_string(), message });
    }
    let schema = schema_of(columns, &final_path)?;
    let file = File::create(&temporary).map_err(io_error(&temporary))?;
    let props = Arc::new(WriterProperties::builder().set_created_by(format!("uuvlmi {}", crate::render::VERSION)).build());
    let pe = parquet_error(&temporary);
    let mut writer = SerializedFileWriter::new(file, schema, props).map_err(&pe)?;
    let mut group = writer.next_row_group().map_err(&pe)?;
    let mut at = 0;
    while let Some(mut column) = group.next_column().map_err(&pe)? {
        let c = &columns[at];
        match &c.values {
            ColumnValues::Float(v) => {
                let (values, defs) = levels(v, c.nullable);
                column.typed::<DoubleType>().write_batch(&values, defs.as_deref(), None).map_err(&pe)?;
            }
            ColumnValues::Int(v) => {
                let (values, defs) = levels(v, c.nullable);
                column.typed::<Int64Type>().write_batch(&values, defs.as_deref(), None).map_err(&pe)?;
            }
            ColumnValues::Bool(v) => {
                let (values, defs) = levels(v, c.nullable);
                column.typed::<BoolType>().write_batch(&values, defs.as_deref(), None).map_err(&pe)?;
            }
            ColumnValues::Text(v) => {
                let (values, defs) = levels(v, c.nullable);
                let values: Vec<ByteArray> = values.into_iter().map(|s| ByteArray::from(s.into_bytes())).collect();
                column.typed::<ByteArrayType>().write_batch(&values, defs.as_deref(), None).map_err(&pe)?;
            }
        }
        column.close().map_err(&pe)?;
        at += 1;
    }
    group.close().map_err(&pe)?;
    let file = writer.into_inner().map_err(&pe)?;
    file.sync_all().map_err(io_error(&temporary))?;
    drop(file);
    std::fs::rename(&temporary, &final_path).map_err(io_error(&final_path))?;
    Ok(final_path)
}

/// Writes `text` to `path` through a temporary file, synced to disk, then renamed over it.
pub(crate) fn write_text_atomically(path: &Path, text: &str) -> Result<(), ResultsError> {
    use std::io::Write;
    let temporary = path.with_extension("json.tmp");
    let mut file = File::create(&temporary).map_err(io_error(&temporary))?;
    file.write_all(text.as_bytes()).and_then(|()| file.sync_all()).map_err(io_error(&temporary))?;
    drop(file);
    std::fs::rename(&temporary, path).map_err(io_error(path))
}
