//! `--export-sdpa DIR`: every SDP a job solves is also written as `DIR/NNNN-<label>.dat-s`
//! (SDPA sparse format, [`lmi::sdpa`]) before it is solved, so it can be re-solved with any SDP
//! solver (or `uuvlmi sdp --file`).

use std::path::Path;
use std::sync::Arc;

use lmi::sdpa::{ExportScope, SdpaExport};

use crate::app::AppError;

/// While the returned scope lives, every SDP solved in the process is exported into `dir`
/// (nothing when `dir` is `None`). The counter is shared by rayon's threads.
pub(crate) fn export_scope(dir: Option<&Path>, label: &str) -> Result<Option<ExportScope>, AppError> {
    let Some(dir) = dir else { return Ok(None) };
    if dir.exists() && !dir.is_dir() {
        return Err(AppError::invalid(
            "export_sdpa",
            format!("{} exists and is not a folder: --export-sdpa writes one .dat-s file per SDP into a folder", dir.display()),
        ));
    }
    let sink = SdpaExport::new(dir, label).map_err(|e| AppError::invalid("export_sdpa", e.to_string()))?;
    Ok(Some(ExportScope::new(Arc::new(sink))))
}
