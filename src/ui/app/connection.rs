//! The live device in the wizard: opening and closing it, its samples each frame, and
//! what the user is told when it is lost, comes back or ends.

use super::*;
use crate::ui::device::{Change, Device};

/// The measured rate may differ this much (relative) from the buffer's before it is resized.
const RATE_SLACK: f64 = 0.15;

impl PlumbApp {
    /// Open the device set up in the settings; its stream is recorded beside the session.
    pub(super) fn connect_device(&mut self) {
        self.disconnect_device();
        let d = &self.settings.device;
        let (spec, line) = match (d.spec(), d.line_config()) {
            (Ok(s), Ok(l)) => (s, l),
            (Err(e), _) | (_, Err(e)) => return self.notify(Level::Error, e),
        };
        // Poses of another source do not belong with this device's: it gets a session of its
        // own (the last one is saved, closed, with everything it holds), and its own noise floor.
        let same = self.session.stream.as_ref().is_some_and(|s| s.source == spec.to_string());
        let captured = !self.poses.is_empty() || self.fit.is_some();
        let next = (!same && captured).then(|| new_session(&self.settings, &self.session.id));
        let id = next.as_ref().map_or(self.session.id.clone(), |s| s.id.clone());
        let record_to = d.record.then(|| self.stream_path_for(&id));
        match Device::open_with(spec.clone(), line, d.xsens_options(), record_to.clone()) {
            Ok(mut dev) => {
                // One time line for the whole session: a new connection carries on after
                // everything captured so far (the poses' times and the gyroscope's stay valid).
                let last = [
                    self.buffer.last_time(),
                    self.poses.iter().map(|p| p.t_end).reduce(f64::max),
                    self.gyro_log.times.last().copied(),
                ]
                .into_iter()
                .flatten()
                .reduce(f64::max);
                if let Some(t) = last.filter(|_| next.is_none()) {
                    dev.continue_after(t);
                }
                if let Some(next) = next {
                    let old = self.session.id.clone();
                    self.start_session(next);
                    self.notify(
                        Level::Info,
                        format!("a new session for {spec}; the last source's poses stay in session {old}"),
                    );
                }
                if !same {
                    self.noise = None;
                    self.still_gyro = None;
                    self.still_density = None;
                    self.still_check = None;
                    self.gyro_log.clear();
                    self.mag_log.clear();
                }
                self.sim = None;
                self.analysis = None;
                self.settings.source = SourceKind::Device;
                self.buffer = self.buffer.emptied();
                self.temps.clear();
                self.temp_start_c = None;
                // Earlier connections of this session keep their files (resume, reconnect by hand).
                let mut files = self.session.stream.take().map(|s| s.files).unwrap_or_default();
                files.extend(record_to);
                self.session.stream = Some(StreamRecord { source: spec.to_string(), files });
                self.device = Some(dev);
                self.notify(Level::Info, format!("connected to {spec}"));
            }
            Err(e) => self.notify(Level::Error, e.to_string()),
        }
    }

    /// Start on a source given on the command line (`plumb --source SPEC`).
    pub fn open_source(&mut self, spec: &crate::source::spec::SourceSpec) {
        if self.settings.device.set_spec(spec) {
            // On the device panel even when it cannot be opened, to put right what is wrong.
            self.handle(Action::ChooseSource(SourceKind::Device));
            self.connect_device();
        } else {
            self.handle(Action::ChooseSource(SourceKind::Simulator));
        }
    }

    /// Close the device (its thread stops and the recording is flushed).
    pub(super) fn disconnect_device(&mut self) {
        if let Some(d) = self.device.take() {
            let recorded = d.record_path.as_ref().map(|p| format!("; its stream is in {}", p.display()));
            // Stopping the source puts an MTi back as it was found; its status says how that went.
            let status = d.status_cell();
            drop(d);
            let restored = status.lock().ok().and_then(|s| s.xsens.as_ref().and_then(|x| x.restored.clone()));
            self.notify(
                Level::Info,
                format!(
                    "disconnected{}{}",
                    recorded.unwrap_or_default(),
                    restored.map(|r| format!("; {r}")).unwrap_or_default()
                ),
            );
        }
    }

    /// A new file for the live stream of session `id` beside its session file:
    /// `ID.stream.csv`, then `ID.stream-2.csv`, … so that no earlier recording is overwritten.
    fn stream_path_for(&self, id: &str) -> PathBuf {
        let dir = self.settings.sessions_dir();
        let stem = crate::io::session::first_free(&format!("{id}.stream"), |s| dir.join(format!("{s}.csv")).exists());
        dir.join(format!("{stem}.csv"))
    }

    /// List the serial ports, with the names the system gives them.
    pub(super) fn refresh_ports(&mut self) {
        // serialport lists Linux ports from sysfs and panics when it is not mounted (some
        // containers): say so instead.
        if cfg!(target_os = "linux") && !std::path::Path::new("/sys/class/tty").is_dir() {
            return self
                .notify(Level::Warning, "cannot list the serial ports (no /sys/class/tty): type the port's path");
        }
        match serialport::available_ports() {
            Ok(ports) => {
                self.ports = ports
                    .into_iter()
                    .map(|p| {
                        let name = match p.port_type {
                            serialport::SerialPortType::UsbPort(u) => {
                                let words: Vec<String> = [u.manufacturer, u.product].into_iter().flatten().collect();
                                if words.is_empty() {
                                    format!("USB {:04x}:{:04x}", u.vid, u.pid)
                                } else {
                                    words.join(" ")
                                }
                            }
                            serialport::SerialPortType::BluetoothPort => "Bluetooth".into(),
                            serialport::SerialPortType::PciPort => "PCI".into(),
                            serialport::SerialPortType::Unknown => String::new(),
                        };
                        (p.port_name, name)
                    })
                    .collect();
                if self.ports.is_empty() {
                    self.notify(Level::Info, "no serial ports found: plug the board in, or type the port's path");
                }
            }
            Err(e) => self.notify(Level::Warning, format!("cannot list the serial ports: {e}; type the port's path")),
        }
    }

    /// Take the device's samples into the live buffer and react to its connection.
    /// The device's samples that have arrived: into the live buffer, the temperature line,
    /// the gyroscope's log and a noise run that is recording.
    fn drain_device(&mut self) {
        let Some(dev) = self.device.as_mut() else { return };
        self.gyro_log.units = dev.status.gyro_units.or(self.gyro_log.units);
        self.mag_log.units = dev.status.mag_units.or(self.mag_log.units);
        let (buffer, temps, temp0, gyro, noise) =
            (&mut self.buffer, &mut self.temps, &mut self.temp_start_c, &mut self.gyro_log, &mut self.noise_screen);
        let mag = &mut self.mag_log;
        dev.drain(|t, s| {
            take_sample(buffer, temps, temp0, gyro, t, s);
            if let Some(m) = s.mag {
                mag.push(t, m);
            }
            Self::feed_noise(noise, t, s.acc_mps2, s.gyro, gyro.units);
        });
    }

    pub(super) fn pump_device(&mut self) {
        self.drain_device();
        if self.stale.is_some() && !self.buffer.is_empty() {
            self.stale = None; // data again
        }
        let Some(dev) = self.device.as_mut() else { return };
        if let Some(rate) = dev.rate_hz()
            && (rate / self.buffer.rate_hz() - 1.0).abs() > RATE_SLACK
        {
            self.buffer = self.buffer.resized(rate);
        }
        let Some(change) = dev.refresh() else { return };
        if change == Change::Finished {
            // The source hands everything over before it says it has ended.
            self.drain_device();
        }
        let kept = poses_kept(self.poses.len());
        match change {
            Change::Lost(why) => {
                // Nothing captured is touched; the stillness starts afresh when data returns.
                // The last samples stay on screen, greyed, with the time they stopped.
                let clock = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
                let since = format!("{} UTC", clock.get(11..19).unwrap_or(&clock));
                self.stale = Some(Stale { buffer: self.buffer.clone(), since });
                self.buffer = self.buffer.emptied();
                if self.still_check.is_some() {
                    self.still_check = Some(StillCheck { started_s: f64::NAN });
                }
                self.notify(Level::Warning, format!("disconnected: {why}. Reconnecting by itself; {kept}"));
            }
            Change::Back => self.notify(Level::Info, "the device is back: carry on"),
            Change::Finished => self.notify(Level::Info, format!("the stream ended; {kept}")),
        }
    }
}

/// One device sample into the live buffer (a clipped one breaks the stillness) and its
/// temperature into the temperature line, which keeps the buffer's span.
fn take_sample(
    buffer: &mut LiveBuffer,
    temps: &mut std::collections::VecDeque<(f64, f64)>,
    temp0: &mut Option<f64>,
    gyro: &mut crate::ui::app::GyroLog,
    t: f64,
    s: &crate::source::run::TimedSample,
) {
    if let Some(g) = s.gyro {
        gyro.push(t, g);
    }
    if s.clipped {
        buffer.push_clipped(t, s.acc_mps2);
    } else {
        buffer.push(t, s.acc_mps2);
    }
    if let Some(c) = s.temp_c {
        temp0.get_or_insert(c);
        temps.push_back((t, c));
        while temps.front().is_some_and(|f| f.0 < t - KEEP_S) {
            temps.pop_front();
        }
    }
}
