//! File dialogs, off the UI thread. The native ones run rfd on a named thread and
//! deliver the answer through a bounded channel; tests script the answers. Every
//! dialog may answer `None` (cancelled, or no dialog available), and the app copes.

use std::path::PathBuf;

use crossbeam_channel::{Receiver, Sender, bounded};

/// Which dialog.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DialogKind {
    OpenRecording,
    /// A recording to replay as a live stream.
    OpenReplay,
    SaveSession,
    SaveCompareCsv,
    SaveCompareMarkdown,
    /// The result in an export format.
    SaveExport(crate::io::export::Format),
    /// The printable HTML report.
    SaveReport,
    /// A still recording or bag for the Noise screen.
    OpenNoiseRecording,
    /// A device model's specification (TOML).
    OpenSpec,
    /// The accelerometer's file of a pair (imu_tk's layout), then the gyroscope's.
    OpenNoisePairAcc,
    OpenNoisePairGyro,
    /// Kalibr's imu.yaml.
    SaveKalibr,
    /// The Allan deviation curves as CSV.
    SaveNoiseCsv,
    /// The report with the noise section.
    SaveNoiseReport,
    /// The lab's settings for certificates (lab.toml).
    OpenLab,
    /// A calibration certificate (PDF).
    SaveCertificate,
}

/// A source of dialog answers.
pub trait Dialogs {
    /// Open a dialog (a second request while one is open is ignored).
    fn request(&mut self, kind: DialogKind, suggested_name: &str);
    /// An answer, if one has arrived.
    fn poll(&mut self) -> Option<(DialogKind, Option<PathBuf>)>;
}

/// rfd dialogs on the thread `plumb-dialog`.
pub struct NativeDialogs {
    tx: Sender<(DialogKind, Option<PathBuf>)>,
    rx: Receiver<(DialogKind, Option<PathBuf>)>,
    open: bool,
}

impl Default for NativeDialogs {
    fn default() -> Self {
        let (tx, rx) = bounded(4);
        Self { tx, rx, open: false }
    }
}

impl Dialogs for NativeDialogs {
    fn request(&mut self, kind: DialogKind, suggested_name: &str) {
        if self.open {
            return;
        }
        let tx = self.tx.clone();
        let name = suggested_name.to_string();
        let spawned = std::thread::Builder::new().name("plumb-dialog".into()).spawn(move || {
            let d = rfd::FileDialog::new();
            let path = match kind {
                DialogKind::OpenRecording | DialogKind::OpenReplay => d
                    .set_title(if kind == DialogKind::OpenRecording {
                        "Open a recording"
                    } else {
                        "Replay a recording"
                    })
                    .add_filter("recordings", &["csv", "tsv", "txt", "mat", "dat", "log"])
                    .add_filter("all files", &["*"])
                    .pick_file(),
                DialogKind::SaveSession => d
                    .set_title("Save the session")
                    .set_file_name(&name)
                    .add_filter("Plumb session", &["json"])
                    .save_file(),
                DialogKind::SaveExport(f) => d
                    .set_title("Export the calibration")
                    .set_file_name(&name)
                    .add_filter(f.extension(), &[f.extension()])
                    .save_file(),
                DialogKind::OpenNoiseRecording => d
                    .set_title("Open a still recording or bag")
                    .add_filter("recordings and bags", &["csv", "tsv", "txt", "mat", "dat", "log", "gz", "bag", "mcap"])
                    .add_filter("all files", &["*"])
                    .pick_file(),
                DialogKind::OpenNoisePairAcc | DialogKind::OpenNoisePairGyro => d
                    .set_title(if kind == DialogKind::OpenNoisePairAcc {
                        "The accelerometer's file (1 of 2)"
                    } else {
                        "The gyroscope's file (2 of 2)"
                    })
                    .add_filter("recordings", &["csv", "tsv", "txt", "mat", "dat", "log", "gz"])
                    .add_filter("all files", &["*"])
                    .pick_file(),
                DialogKind::OpenSpec => d
                    .set_title("Open a device model's specification")
                    .add_filter("specification", &["toml"])
                    .add_filter("all files", &["*"])
                    .pick_file(),
                DialogKind::OpenLab => d
                    .set_title("Open the lab's settings")
                    .add_filter("lab settings", &["toml"])
                    .add_filter("all files", &["*"])
                    .pick_file(),
                DialogKind::SaveCertificate => {
                    d.set_title("Save the certificate").set_file_name(&name).add_filter("PDF", &["pdf"]).save_file()
                }
                DialogKind::SaveKalibr => {
                    d.set_title("Save Kalibr's imu.yaml").set_file_name(&name).add_filter("YAML", &["yaml"]).save_file()
                }
                DialogKind::SaveNoiseCsv => {
                    d.set_title("Save the Allan deviation").set_file_name(&name).add_filter("CSV", &["csv"]).save_file()
                }
                DialogKind::SaveNoiseReport => {
                    d.set_title("Save the noise report").set_file_name(&name).add_filter("HTML", &["html"]).save_file()
                }
                DialogKind::SaveReport => {
                    d.set_title("Save the report").set_file_name(&name).add_filter("HTML", &["html"]).save_file()
                }
                DialogKind::SaveCompareCsv => {
                    d.set_title("Export the comparison").set_file_name(&name).add_filter("CSV", &["csv"]).save_file()
                }
                DialogKind::SaveCompareMarkdown => d
                    .set_title("Export the comparison")
                    .set_file_name(&name)
                    .add_filter("Markdown", &["md"])
                    .save_file(),
            };
            let _ = tx.send((kind, path));
        });
        self.open = spawned.is_ok();
    }

    fn poll(&mut self) -> Option<(DialogKind, Option<PathBuf>)> {
        let r = self.rx.try_recv().ok();
        if r.is_some() {
            self.open = false;
        }
        r
    }
}

/// Scripted answers for tests: each request takes the next answer (default `None`).
#[derive(Default)]
pub struct ScriptedDialogs {
    pub answers: std::collections::VecDeque<Option<PathBuf>>,
    pending: Option<DialogKind>,
    /// Every request made, for assertions.
    pub asked: Vec<DialogKind>,
}

impl ScriptedDialogs {
    pub fn new(answers: impl IntoIterator<Item = Option<PathBuf>>) -> Self {
        Self { answers: answers.into_iter().collect(), pending: None, asked: Vec::new() }
    }
}

impl Dialogs for ScriptedDialogs {
    fn request(&mut self, kind: DialogKind, _suggested_name: &str) {
        self.asked.push(kind);
        self.pending = Some(kind);
    }

    fn poll(&mut self) -> Option<(DialogKind, Option<PathBuf>)> {
        let kind = self.pending.take()?;
        Some((kind, self.answers.pop_front().flatten()))
    }
}
