//! Plumb's data folder: the wizard's sessions, the catalogue of calibrations and the lab's
//! settings. `PLUMB_HOME` moves all of it (tests, and labs on a shared drive); otherwise
//! it is the platform's data folder (`~/.local/share/plumb` on Linux).

use std::path::PathBuf;

/// The data folder: `PLUMB_HOME` when set (and not empty), else the platform's.
pub fn data_home() -> PathBuf {
    match std::env::var_os("PLUMB_HOME") {
        Some(h) if !h.is_empty() => PathBuf::from(h),
        _ => directories::ProjectDirs::from("org", "Plumb", "plumb")
            .map(|d| d.data_dir().to_path_buf())
            .unwrap_or_else(|| PathBuf::from("plumb-data")),
    }
}

/// The wizard's sessions folder.
pub fn sessions_dir() -> PathBuf {
    data_home().join("sessions")
}

/// The catalogue of calibrations (SQLite).
pub fn catalogue_path() -> PathBuf {
    data_home().join("catalogue.sqlite")
}
