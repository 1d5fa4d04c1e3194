//! The History screen's state: the catalogue's devices and one device's calibrations, loaded
//! on the worker ([`crate::worker::Command::LoadHistory`]).

pub use crate::io::catalogue::HistoryData;

/// The screen: what is loaded, the parameter plotted, the job under way.
#[derive(Debug, Clone, Default)]
pub struct HistoryScreen {
    pub data: Option<HistoryData>,
    pub loading: Option<u64>,
    pub param: String,
    pub error: Option<String>,
}
