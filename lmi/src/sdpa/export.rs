//! Writing every SDP a program solves to a directory, for re-solving with another solver.

use super::SdpaProblem;
use crate::canon::CanonicalForm;
use crate::error::{LmiError, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The process-wide sink of [`ExportScope`], used when [`crate::SolverSettings::export`] is
/// `None`. Exists for command-line tools whose SDPs are built deep inside (and on rayon
/// threads), where threading a setting through every call would change every signature.
static SCOPED: Mutex<Option<Arc<SdpaExport>>> = Mutex::new(None);

/// While alive, every [`crate::Problem::solve`] in the process without its own
/// [`crate::SolverSettings::export`] writes to this sink. One scope at a time: a second one
/// replaces the first until it ends. Meant for a program's top level, not for libraries.
pub struct ExportScope {
    previous: Option<Arc<SdpaExport>>,
}

impl ExportScope {
    /// Makes `sink` the process-wide sink until the scope is dropped (the previous one, if any,
    /// is restored then).
    pub fn new(sink: Arc<SdpaExport>) -> ExportScope {
        let previous = SCOPED.lock().unwrap_or_else(|p| p.into_inner()).replace(sink);
        ExportScope { previous }
    }
}

impl Drop for ExportScope {
    fn drop(&mut self) {
        *SCOPED.lock().unwrap_or_else(|p| p.into_inner()) = self.previous.take();
    }
}

impl ExportScope {
    /// Whether a scope is alive (its files are numbered in solve order, so a caller that could
    /// solve on several threads should solve in order instead).
    pub fn active() -> bool {
        SCOPED.lock().unwrap_or_else(|p| p.into_inner()).is_some()
    }
}

/// The sink for one solve: the settings' own, else the scoped one.
pub(crate) fn sink_for(own: Option<&Arc<SdpaExport>>) -> Option<Arc<SdpaExport>> {
    own.cloned().or_else(|| SCOPED.lock().unwrap_or_else(|p| p.into_inner()).clone())
}

/// An export sink: [`crate::Problem::solve`] writes each canonical form it is about to solve
/// as `DIR/NNNN-<label>.dat-s` (`NNNN` counts from 1 across threads; the label says which
/// job built it). Shared through an `Arc` in [`crate::SolverSettings::export`].
#[derive(Debug)]
pub struct SdpaExport {
    dir: PathBuf,
    label: String,
    counter: AtomicUsize,
}

impl SdpaExport {
    /// A sink writing into `dir` (created if missing). The label is reduced to
    /// `[A-Za-z0-9_-]` so it is a safe file-name part.
    pub fn new(dir: impl Into<PathBuf>, label: &str) -> Result<SdpaExport> {
        let dir = dir.into();
        std::fs::create_dir_all(&dir).map_err(|e| LmiError::Export { path: dir.display().to_string(), message: e.to_string() })?;
        let label = label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
        Ok(SdpaExport { dir, label, counter: AtomicUsize::new(0) })
    }

    /// The directory the files are written to.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Number of files written so far.
    pub fn count(&self) -> usize {
        self.counter.load(Ordering::SeqCst)
    }

    /// Writes `canon` as the next file; returns its path. The text goes to `NAME.partial` first
    /// and is renamed when complete, so a full disk or a kill never leaves a truncated `.dat-s`
    /// that reads as a problem (a failed write removes its partial file).
    pub fn write(&self, canon: &CanonicalForm) -> Result<PathBuf> {
        let k = self.counter.fetch_add(1, Ordering::SeqCst) + 1;
        let path = self.dir.join(format!("{k:04}-{}.dat-s", self.label));
        let partial = self.dir.join(format!("{k:04}-{}.dat-s.partial", self.label));
        let text = SdpaProblem::from_canonical(canon)?.to_sdpa_string();
        let failed = |e: std::io::Error| {
            let _ = std::fs::remove_file(&partial);
            LmiError::Export { path: path.display().to_string(), message: e.to_string() }
        };
        std::fs::write(&partial, text).map_err(failed)?;
        std::fs::rename(&partial, &path).map_err(failed)?;
        Ok(path)
    }
}
