//! The noise analysis written out: the table the command line prints, Kalibr's
//! `imu.yaml`, the curves as CSV and JSON (SI units), and the HTML report's section.

use std::fmt::Write as _;

use serde_json::{Value, json};

use crate::calib::allan::AxisNoise;
use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::noise::{NoiseReport, SensorNoise};

const AXES: [&str; 3] = ["x", "y", "z"];

/// The unit of coefficient `what` (`'N'`, `'K'` or `'B'`) of a sensor, in its own units.
fn unit(s: &SensorNoise, what: char) -> String {
    let u = &s.units;
    match (s.is_si(), s.is_gyro(), what) {
        (true, true, 'N') => "rad/s/√Hz".into(),
        (true, true, 'K') => "rad/s²/√Hz".into(),
        (true, true, _) => "rad/s".into(),
        (true, false, 'N') => "m/s²/√Hz".into(),
        (true, false, 'K') => "m/s³/√Hz".into(),
        (true, false, _) => "m/s²".into(),
        (false, _, 'N') => format!("{u}/√Hz"),
        (false, _, 'K') => format!("{u}/s/√Hz"),
        (false, _, _) => u.clone(),
    }
}

/// The unit people quote a coefficient in beside the SI one (µg/√Hz, µg; °/√h, °/h): the
/// factor from SI, its decimals and its name; `None` for K and for raw counts.
fn quoted_in(s: &SensorNoise, what: char) -> Option<(f64, usize, &'static str)> {
    let ug = 1e6 / STANDARD_GRAVITY_MPS2;
    match (s.is_si(), s.is_gyro(), what) {
        // (°/s)/√Hz is 60 °/√h; °/s is 3600 °/h.
        (true, true, 'N') => Some((1f64.to_degrees() * 60.0, 4, "°/√h")),
        (true, true, 'B') => Some((1f64.to_degrees() * 3600.0, 2, "°/h")),
        (true, false, 'N') => Some((ug, 1, "µg/√Hz")),
        (true, false, 'B') => Some((ug, 1, "µg")),
        _ => None,
    }
}

/// Per-axis values of a sensor: N, K, B in its units, and in the units people quote
/// (µg/√Hz, µg; °/√h, °/h) when those are SI.
pub fn describe(s: &SensorNoise, out: &mut String) {
    let u = s.units.as_str();
    let head = |what: char| {
        let q = quoted_in(s, what).map(|(_, _, name)| format!(" ({name})")).unwrap_or_default();
        format!("{what} {}{q}", unit(s, what))
    };
    let (n_head, k_head, b_head) = (head('N'), head('K'), format!("{} at τ", head('B')));
    let _ = writeln!(out, "\n{} ({u})", s.name);
    let (d_head, bd_head) = (format!("σ_d {u}"), format!("σ_bd {u}"));
    let _ = writeln!(out, "{:<4} {:>26} {:>28} {:>26} {:>13} {:>13}", "axis", n_head, k_head, b_head, d_head, bd_head);
    let beside = |what: char, v: f64| {
        quoted_in(s, what).map(|(k, digits, _)| format!(" ({:.*})", digits, v * k)).unwrap_or_default()
    };
    for (a, n) in ["x", "y", "z"].iter().zip(&s.axes) {
        let nd = match n.n {
            Some(v) => format!("{v:.3e}{}", beside('N', v)),
            None => "not seen".into(),
        };
        let k = match n.k {
            Some(v) => format!("{v:.3e}"),
            None => format!("not seen (τ up to {:.0} s)", n.tau_max),
        };
        let b = match (n.b, n.tau_b, n.b_upper) {
            (Some(v), Some(t), _) => format!("{v:.3e}{} at {t:.1} s", beside('B', v)),
            (_, _, Some(u)) => format!("no flat region: B ≤ {u:.3e}"),
            _ => format!("not seen (τ up to {:.0} s)", n.tau_max),
        };
        let fs = s.rate_hz.sqrt();
        let d = n.n.map(|v| format!("{:.3e}", v * fs)).unwrap_or_else(|| "—".into());
        let bd = n.k.map(|v| format!("{:.3e}", v / fs)).unwrap_or_else(|| "—".into());
        let _ = writeln!(out, "{a:<4} {nd:>26} {k:>28} {b:>26} {d:>13} {bd:>13}");
    }
    let _ = writeln!(
        out,
        "     (per sample at {:.2} Hz, the discrete values a filter takes: σ_d = N·√f_s, σ_bd = K/√f_s)",
        s.rate_hz
    );
}

/// The whole table: the recording line, the convention, each sensor, the notices.
pub fn text(r: &NoiseReport, name: &str) -> String {
    let mut out = format!(
        "Recording   {name} — {} samples at {:.2} Hz ({:.1} s)\nCoefficients IEEE Std 952, continuous time (Kalibr's convention; per sample σ_d = N·√f_s, σ_bd = K/√f_s)\n",
        r.samples, r.rate_hz, r.duration_s
    );
    for s in &r.sensors {
        describe(s, &mut out);
    }
    out
}

/// The curves as CSV: `sensor,axis,tau_s,adev,lo,hi` (the sensor's units: SI or counts).
pub fn csv(r: &NoiseReport) -> String {
    let mut t = String::from("sensor,axis,tau_s,adev,lo,hi\n");
    for s in &r.sensors {
        for (ax, n) in AXES.iter().zip(&s.axes) {
            let c = &n.curve;
            for i in 0..c.tau.len() {
                let _ = writeln!(t, "{},{ax},{},{:e},{:e},{:e}", s.name, c.tau[i], c.adev[i], c.lo[i], c.hi[i]);
            }
        }
    }
    t
}

pub fn axis_json(n: &AxisNoise, rate_hz: f64) -> Value {
    json!({
        "tau": n.curve.tau, "adev": n.curve.adev, "lo": n.curve.lo, "hi": n.curve.hi,
        "N": n.n, "N_interval": n.n_interval, "K": n.k, "K_interval": n.k_interval, "B": n.b, "tau_B": n.tau_b, "B_upper": n.b_upper,
        "N_discrete": n.n.map(|v| v * rate_hz.sqrt()), "K_discrete": n.k.map(|v| v / rate_hz.sqrt()),
    })
}

/// `{"rate_hz", "duration_s", "accelerometer": {"units", "axes": {"x": …}}, "gyroscope": …}`.
pub fn json(r: &NoiseReport) -> Value {
    let mut v = json!({"rate_hz": r.rate_hz, "duration_s": r.duration_s});
    for s in &r.sensors {
        v[s.name.as_str()] = json!({
            "units": s.units,
            "axes": {
                "x": axis_json(&s.axes[0], s.rate_hz),
                "y": axis_json(&s.axes[1], s.rate_hz),
                "z": axis_json(&s.axes[2], s.rate_hz),
            },
        });
    }
    v
}

/// A coefficient for people: the value in the sensor's units and in the units people quote.
pub fn quoted(s: &SensorNoise, what: char, v: f64) -> String {
    match quoted_in(s, what) {
        Some((k, digits, name)) => format!("{v:.3e} {} ({:.*} {name})", unit(s, what), digits, v * k),
        None => format!("{v:.3e} {}", unit(s, what)),
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The report's section: a table of coefficients per sensor and a log–log SVG of the curves.
pub fn html_section(r: &NoiseReport, source: &str) -> String {
    let mut s = format!(
        "<h2>Noise (Allan deviation)</h2>\n<p>{} — {} samples at {:.2} Hz ({:.1} min) of a still IMU. IEEE Std 952 coefficients, continuous time (Kalibr's convention): N white noise (the −½ line at τ = 1 s), K rate random walk (the +½ line at τ = 3 s), B bias instability (the flat minimum / 0.664). “not seen”: the recording is too short to show it.</p>\n",
        esc(source),
        r.samples,
        r.rate_hz,
        r.duration_s / 60.0
    );
    for sensor in &r.sensors {
        let _ = write!(s, "<table><tr><th>{}</th><th>N</th><th>K</th><th>B (at τ)</th></tr>", esc(&sensor.name));
        for (ax, n) in AXES.iter().zip(&sensor.axes) {
            let show = |v: Option<f64>, w: char| {
                v.map(|v| esc(&quoted(sensor, w, v))).unwrap_or_else(|| format!("not seen (τ ≤ {:.0} s)", n.tau_max))
            };
            let b = match (n.b, n.tau_b, n.b_upper) {
                (Some(b), Some(t), _) => format!("{} at {t:.1} s", esc(&quoted(sensor, 'B', b))),
                (_, _, Some(u)) => format!("no flat region: B ≤ {}", esc(&quoted(sensor, 'B', u))),
                _ => show(None, 'B'),
            };
            let _ =
                write!(s, "<tr><td>{ax}</td><td>{}</td><td>{}</td><td>{b}</td></tr>", show(n.n, 'N'), show(n.k, 'K'));
        }
        s.push_str("</table>\n");
    }
    s.push_str("<div class=\"figs\">");
    for sensor in &r.sensors {
        s.push_str(&svg_curves(sensor));
    }
    s.push_str("</div>\n");
    s
}

/// A log–log SVG of a sensor's three curves with their intervals.
fn svg_curves(sensor: &SensorNoise) -> String {
    let (w, h, pad) = (360.0, 240.0, 44.0);
    let pts = sensor.axes.iter().flat_map(|a| {
        a.curve
            .tau
            .iter()
            .zip(&a.curve.adev)
            .chain(a.curve.tau.iter().zip(&a.curve.lo).chain(a.curve.tau.iter().zip(&a.curve.hi)))
    });
    let (mut tx, mut ty) = ((f64::INFINITY, f64::NEG_INFINITY), (f64::INFINITY, f64::NEG_INFINITY));
    for (t, a) in pts.filter(|(t, a)| **t > 0.0 && **a > 0.0) {
        tx = (tx.0.min(t.log10()), tx.1.max(t.log10()));
        ty = (ty.0.min(a.log10()), ty.1.max(a.log10()));
    }
    if !(tx.0.is_finite() && ty.0.is_finite()) {
        return String::new();
    }
    let (tx, ty) =
        ((tx.0.floor(), tx.1.ceil().max(tx.0.floor() + 1.0)), (ty.0.floor(), ty.1.ceil().max(ty.0.floor() + 1.0)));
    let x = |t: f64| pad + (t.log10() - tx.0) / (tx.1 - tx.0) * (w - pad - 10.0);
    let y = |a: f64| h - pad + 10.0 - (a.log10() - ty.0) / (ty.1 - ty.0) * (h - pad - 10.0);
    let mut s = format!(
        "<div class=\"fig\"><svg viewBox=\"0 0 {w} {h}\" xmlns=\"http://www.w3.org/2000/svg\" font-size=\"9\">"
    );
    for d in (tx.0 as i32)..=(tx.1 as i32) {
        let xv = x(10f64.powi(d));
        let _ = write!(
            s,
            "<line x1=\"{xv:.1}\" y1=\"10\" x2=\"{xv:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/><text x=\"{xv:.1}\" y=\"{:.1}\" text-anchor=\"middle\">1e{d}</text>",
            h - pad + 10.0,
            h - pad + 22.0
        );
    }
    for d in (ty.0 as i32)..=(ty.1 as i32) {
        let yv = y(10f64.powi(d));
        let _ = write!(
            s,
            "<line x1=\"{pad}\" y1=\"{yv:.1}\" x2=\"{:.1}\" y2=\"{yv:.1}\" stroke=\"#ddd\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">1e{d}</text>",
            w - 10.0,
            pad - 4.0,
            yv + 3.0
        );
    }
    let colours = ["#d1495b", "#2e8b57", "#3066be"];
    for (a, c) in sensor.axes.iter().zip(colours) {
        let k = &a.curve;
        let line = |v: &[f64]| {
            k.tau
                .iter()
                .zip(v)
                .filter(|(t, v)| **t > 0.0 && **v > 0.0)
                .map(|(t, v)| format!("{:.1},{:.1}", x(*t), y(*v)))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = write!(
            s,
            "<polyline fill=\"none\" stroke=\"{c}\" stroke-opacity=\"0.35\" stroke-dasharray=\"2 2\" points=\"{}\"/><polyline fill=\"none\" stroke=\"{c}\" stroke-opacity=\"0.35\" stroke-dasharray=\"2 2\" points=\"{}\"/><polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\" points=\"{}\"/>",
            line(&k.lo),
            line(&k.hi),
            line(&k.adev)
        );
    }
    let _ = write!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">τ, s</text><text x=\"12\" y=\"12\">{} Allan deviation, {} (x red, y green, z blue)</text></svg></div>",
        (w + pad) / 2.0,
        h - 4.0,
        esc(&sensor.name),
        esc(&sensor.units)
    );
    s
}

/// Kalibr's `imu.yaml`: the worst axis of each coefficient, a comment saying how each was
/// read; a random walk the recording did not show is its upper bound from the longest τ
/// (Kalibr refuses 0), with a comment and a notice.
pub fn kalibr_yaml(r: &NoiseReport, topic: &str, notices: &mut Vec<String>) -> Result<String, String> {
    let rate = r.rate_hz;
    let (Some(acc), Some(gyro)) = (r.accelerometer(), r.gyroscope()) else {
        return Err(
            "Kalibr's imu.yaml needs both the accelerometer and the gyroscope: this recording has no gyroscope".into(),
        );
    };
    if acc.units != "m/s²" || gyro.units != "rad/s" {
        return Err(format!(
            "Kalibr's imu.yaml is in m/s² and rad/s, but this recording is in {} and {}: give --counts-per-g (and --zero) or --units, and --gyro-units",
            acc.units, gyro.units
        ));
    }
    let mut t = String::from(
        "# Kalibr IMU noise model, written by plumb noise (IEEE Std 952 on the Allan deviation, continuous time).\n",
    );
    let mut value = |s: &SensorNoise, what: &str, key: &str, t: &mut String| -> Result<(), String> {
        let (worst, axis) = s
            .axes
            .iter()
            .zip(["x", "y", "z"])
            .filter_map(|(n, a)| if what == "N" { n.n } else { n.k }.map(|v| (v, a)))
            .fold(
                (None, ""),
                |best: (Option<f64>, &str), (v, a)| if best.0.is_none_or(|b| v > b) { (Some(v), a) } else { best },
            );
        match (worst, what) {
            (Some(v), "N") => {
                let _ = writeln!(t, "# {key}: the −½ line at τ = 1 s, worst axis ({axis})");
                let _ = writeln!(t, "{key}: {v:.6e}");
            }
            (Some(v), _) => {
                let _ = writeln!(t, "# {key}: the +½ line at τ = 3 s, worst axis ({axis})");
                let _ = writeln!(t, "{key}: {v:.6e}");
            }
            (None, "N") => return Err(format!("the {} shows no white noise: the recording is too short", s.name)),
            (None, _) => {
                let (bound, tmax) = s
                    .axes
                    .iter()
                    .filter_map(|n| n.random_walk_upper_bound().map(|b| (b, n.tau_max)))
                    .fold((0.0f64, 0.0f64), |m, (b, tm)| (m.0.max(b), m.1.max(tm)));
                let _ = writeln!(
                    t,
                    "# {key}: NOT SEEN: the recording (τ up to {tmax:.0} s) is too short to show the random walk; this is its upper bound from the longest τ"
                );
                let _ = writeln!(t, "{key}: {bound:.6e}");
                notices.push(format!(
                    "warning: {key} is an upper bound ({bound:.3e}), not a measurement: record longer (hours) to see the {} random walk",
                    s.name
                ));
            }
        }
        Ok(())
    };
    value(acc, "N", "accelerometer_noise_density", &mut t)?;
    value(acc, "K", "accelerometer_random_walk", &mut t)?;
    value(gyro, "N", "gyroscope_noise_density", &mut t)?;
    value(gyro, "K", "gyroscope_random_walk", &mut t)?;
    let _ = writeln!(t, "rostopic: {topic}\nupdate_rate: {rate:.3}");
    Ok(t)
}

/// Why a streamed analysis gave nothing.
#[derive(Debug, thiserror::Error)]
pub enum StreamedError {
    #[error(transparent)]
    Read(#[from] crate::io::text::ReadError),
    #[error(transparent)]
    Noise(#[from] crate::calib::noise::NoiseError),
}

/// The lines of a file (an upper bound on its rows), counted in 8 MiB reads.
fn count_lines(path: &std::path::Path) -> std::io::Result<usize> {
    use std::io::Read;
    let mut f = std::fs::File::open(path)?;
    let mut buf = vec![0u8; 8 << 20];
    let (mut lines, mut last) = (0usize, b'\n');
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        lines += memchr::memchr_iter(b'\n', &buf[..n]).count();
        last = buf[n - 1];
    }
    Ok(lines + usize::from(last != b'\n'))
}

/// [`crate::calib::noise::analyse`] of a plain text recording read block by block
/// ([`crate::io::text::stream_recording`]) into running Allan sums
/// ([`crate::calib::allan::Streaming`]), for recordings too long to hold: memory is the
/// rings (2 × the longest cluster of each axis) and one block, not the recording. The
/// cluster sizes come from the file's line count (10 per decade up to a tenth of it), or
/// from `taus` at the rate of the first block's times (or the rate given). A file that
/// cannot be streamed gives [`crate::io::text::ReadError::NotStreamed`].
pub fn analyse_streamed(
    path: &std::path::Path,
    options: &crate::io::text::ReadOptions,
    taus: Option<&[f64]>,
) -> Result<NoiseReport, StreamedError> {
    use crate::calib::allan;
    use crate::calib::noise::{self, Running};
    use crate::calib::recording::Units;
    use crate::io::text::ReadError;
    let name = path.display().to_string();
    noise::check_taus(taus)?;
    let lines = count_lines(path).map_err(|cause| ReadError::Io { path: name.clone(), cause })?;
    let mut running: Option<Running> = None;
    let mut unknown_rate = false;
    let mut sink = |times: &[f64], acc: &[[f64; 3]], gyro: &[[f64; 3]]| {
        if unknown_rate || acc.is_empty() {
            return;
        }
        if running.is_none() {
            let ms = match taus {
                None => allan::log_sizes(lines, 10),
                Some(t) => {
                    let rate = match (options.rate_hz, times.first(), times.last()) {
                        (Some(r), _, _) => r,
                        (None, Some(a), Some(b)) if b > a => (times.len() - 1) as f64 / (b - a),
                        _ => {
                            unknown_rate = true;
                            return;
                        }
                    };
                    noise::cluster_sizes(lines, rate, Some(t))
                }
            };
            running = Some(Running::new(&ms, !gyro.is_empty()));
        }
        if let Some(r) = running.as_mut() {
            r.push(acc, gyro);
        }
    };
    let read = crate::io::text::stream_recording(path, options, &mut sink)?;
    let Some(running) = running.filter(|_| !unknown_rate) else {
        return Err(
            ReadError::NotStreamed { path: name, message: "no time in the first block for --tau".into() }.into()
        );
    };
    let meta = read.meta;
    let rate = meta.rate_hz;
    let duration_s = if rate > 0.0 { (read.rows.max(1) - 1) as f64 / rate } else { 0.0 };
    let acc_si = meta.units() != Units::Raw;
    let gyro = match read.gyro {
        true => Some(noise::gyro_si(meta.gyro_units)?),
        false => None,
    };
    let sensors = running.sensors(rate, if acc_si { "m/s²" } else { "counts" }, read.acc_factor, gyro);
    let mut notices = meta.notices.clone();
    notices.push(format!("{name}: read block by block ({} rows; the cluster sizes from its {lines} lines)", read.rows));
    let still = running.stillness();
    Ok(noise::finish(sensors, rate, duration_s, read.rows, notices, still, acc_si.then_some(read.acc_factor))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor(name: &str, units: &str) -> SensorNoise {
        SensorNoise { name: name.into(), units: units.into(), rate_hz: 100.0, axes: Vec::new() }
    }

    #[test]
    fn coefficients_carry_their_units_and_the_quoted_ones() {
        let acc = sensor("accelerometer", "m/s²");
        assert_eq!(quoted(&acc, 'N', 150e-6 * STANDARD_GRAVITY_MPS2), "1.471e-3 m/s²/√Hz (150.0 µg/√Hz)");
        assert_eq!(quoted(&acc, 'K', 1e-4), "1.000e-4 m/s³/√Hz");
        let gyro = sensor("gyroscope", "rad/s");
        // 0.01 (°/s)/√Hz is 0.6 °/√h; 10 °/h in rad/s.
        assert_eq!(quoted(&gyro, 'N', 0.01f64.to_radians()), "1.745e-4 rad/s/√Hz (0.6000 °/√h)");
        assert_eq!(quoted(&gyro, 'B', 10f64.to_radians() / 3600.0), "4.848e-5 rad/s (10.00 °/h)");
        // Raw counts: the density is counts/√Hz, nothing quoted beside it.
        let raw = sensor("gyroscope", "counts");
        assert_eq!(quoted(&raw, 'N', 2.83), "2.830e0 counts/√Hz");
        assert_eq!(quoted(&raw, 'K', 0.01), "1.000e-2 counts/s/√Hz");
    }
}
