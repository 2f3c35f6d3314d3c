//! Reading JSON input files with errors that name the field (`adjacency[1]: invalid type: …`),
//! not only a line and column.

/// A malformed or mistyped JSON input, with the path of the offending field.
#[derive(Debug, thiserror::Error)]
#[error("{}{inner}", if path.is_empty() || path == "." { String::new() } else { format!("{path}: ") })]
pub struct JsonError {
    /// The field, e.g. `adjacency[1][0]`; empty for the document itself.
    pub path: String,
    /// serde_json's error (its line and column are those of the document).
    pub inner: serde_json::Error,
}

/// `serde_json::from_str`, naming the field an error is about.
pub fn from_str<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, JsonError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| JsonError { path: e.path().to_string(), inner: e.into_inner() })?;
    de.end().map_err(|inner| JsonError { path: String::new(), inner })?;
    Ok(value)
}

/// Largest input file read, in bytes: 100 MB, far above any graph, gains, scenario, vehicle or
/// delay-system file (the largest shipped is under 100 kB) and below what exhausts memory.
pub(crate) const MAX_INPUT_BYTES: u64 = 100_000_000;

/// Reads a text input of at most `limit` bytes. The bound is applied while reading, not from
/// the file's metadata, so a device (`/dev/zero`), a FIFO or a link to one cannot make it read
/// until memory runs out.
pub(crate) fn read_bounded(path: &std::path::Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?.take(limit.saturating_add(1)).read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {limit} bytes, the most an input file may have"),
        ));
    }
    Ok(text)
}
