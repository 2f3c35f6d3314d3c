//! Campaigns (`src/campaign/`, `src/app/campaign.rs`): the description's validation and job
//! count, and local runs: Parquet rows read back against the library's own answers, resuming,
//! rows independent of the thread count, the command line; reading a results folder back
//! (`campaign report`).

mod cli;
mod jobs;
mod report;
mod run;
mod spec;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;

/// A fresh folder for `tag` under this test binary's temporary directory.
pub(crate) fn fresh_dir(tag: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("campaign-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Every row of every `part-*.parquet` file of `dir`, read with the parquet crate's record
/// reader (not the library's), as column name → value.
pub(crate) fn read_rows(dir: &Path) -> Vec<BTreeMap<String, Field>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("part-") && p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    let mut rows = Vec::new();
    for f in files {
        let reader = SerializedFileReader::new(std::fs::File::open(&f).unwrap()).unwrap();
        for row in reader.get_row_iter(None).unwrap() {
            rows.push(row.unwrap().get_column_iter().map(|(k, v)| (k.clone(), v.clone())).collect());
        }
    }
    rows
}

/// The text of column `name`.
pub(crate) fn text(row: &BTreeMap<String, Field>, name: &str) -> String {
    match &row[name] {
        Field::Str(s) => s.clone(),
        other => panic!("{name}: not text: {other:?}"),
    }
}

/// The number of column `name` (`None` for null).
pub(crate) fn number(row: &BTreeMap<String, Field>, name: &str) -> Option<f64> {
    match &row[name] {
        Field::Double(x) => Some(*x),
        Field::Null => None,
        other => panic!("{name}: not a double: {other:?}"),
    }
}
