//! The certificate as a PDF: A4, DejaVu Sans embedded. In order: the lab and the
//! certificate's number, the customer, the item, the method, the dates, the conditions, the
//! results of each triad with U and k (in the Results screen's units, with the digits U
//! supports), the uncertainty budget, the pose coverage sphere and the residuals, the
//! conformity statement, the remarks, the traceability statement and the signatures;
//! "page n of N" on every page.

use super::{Subject, with_uncertainty};
use crate::calib::gyro::GYRO_PARAM_NAMES;
use crate::calib::model::PARAM_NAMES;
use crate::calib::uncertainty::ParamUncertainty;
use crate::io::catalogue::day;
use crate::io::pdf::{Align, BLACK, Document, Face, GREY, LIGHT, PAGE_HEIGHT, PAGE_WIDTH, Rgb};
use crate::io::result_file::{Uncertainty, acc_shown, gyro_shown, mg};

const MARGIN: f32 = 48.0;
const TOP: f32 = 60.0;
const BOTTOM: f32 = PAGE_HEIGHT - 64.0;
const WIDTH: f32 = PAGE_WIDTH - 2.0 * MARGIN;
const KEY_WIDTH: f32 = 128.0;
const ACCENT: Rgb = [0.11, 0.35, 0.62];
const BAD: Rgb = [0.75, 0.16, 0.12];
const WARN: Rgb = [0.72, 0.45, 0.0];
const OK: Rgb = [0.12, 0.50, 0.25];

/// One parameter's line of a triad's results.
pub struct Row {
    pub name: &'static str,
    pub value: String,
    pub expanded: String,
    pub unit: &'static str,
    pub verdict: Option<crate::calib::conformity::Verdict>,
    /// The budget's terms in the shown unit (short name, u), then u and U.
    pub budget: Vec<(String, f64)>,
    pub u: f64,
    pub big_u: f64,
}

/// A triad's rows, as printed: the values and U in the Results screen's units.
pub fn triad_rows(s: &Subject, triad: &str) -> Vec<Row> {
    let r = s.result;
    let g = r.gravity.value;
    let judged = |name: &str| {
        r.conformity
            .as_ref()
            .and_then(|c| c.judgements.iter().find(|j| j.triad == triad && j.param == name))
            .map(|j| j.verdict)
    };
    let row = |name: &'static str, value: f64, factor: f64, unit: &'static str, u: Option<&ParamUncertainty>| {
        let big_u = u.map(|u| u.expanded).unwrap_or(f64::NAN);
        let (value, expanded) = with_uncertainty(value * factor, big_u * factor);
        Row {
            name,
            value,
            expanded,
            unit,
            verdict: judged(name),
            budget: u
                .map(|u| u.budget.iter().map(|t| (short_name(&t.name), t.u * factor)).collect())
                .unwrap_or_default(),
            u: u.map(|u| u.u * factor).unwrap_or(f64::NAN),
            big_u: big_u * factor,
        }
    };
    let lookup = |u: Option<&Uncertainty>, name: &str| u.and_then(|u| u.get(name)).cloned();
    match triad {
        "accelerometer" => {
            let a = &r.accelerometer;
            let p = a.params.to_array();
            (0..PARAM_NAMES.len())
                .map(|i| {
                    let (k, unit) = acc_shown(i, a.input_units, g);
                    row(PARAM_NAMES[i], p[i], k, unit, lookup(a.uncertainty.as_ref(), PARAM_NAMES[i]).as_ref())
                })
                .collect()
        }
        _ => {
            let Some(gy) = &r.gyroscope else { return Vec::new() };
            let p = gy.params.to_array();
            (0..GYRO_PARAM_NAMES.len())
                .map(|i| {
                    let (k, unit) = gyro_shown(i, gy.input_units);
                    row(
                        GYRO_PARAM_NAMES[i],
                        p[i],
                        k,
                        unit,
                        lookup(gy.uncertainty.as_ref(), GYRO_PARAM_NAMES[i]).as_ref(),
                    )
                })
                .collect()
        }
    }
}

/// A budget term's short name: the words before its colon ("local gravity").
fn short_name(name: &str) -> String {
    name.split(':').next().unwrap_or(name).trim().to_string()
}

/// `v` to two significant digits, plain.
fn two_digits(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let e = v.abs().log10().floor() as i32;
    let d = (1 - e).clamp(0, 12) as usize;
    format!("{v:.d$}")
}

/// The page being laid out and where on it.
struct Layout<'a> {
    doc: Document,
    page: usize,
    y: f32,
    s: &'a Subject<'a>,
}

impl<'a> Layout<'a> {
    fn new_page(&mut self) {
        self.page = self.doc.add_page();
        self.y = TOP;
        let title = format!("Calibration certificate {}", self.s.number);
        self.doc.text(self.page, MARGIN, 36.0, 8.0, Face::Regular, GREY, self.s.lab.file.name.trim(), Align::Left);
        self.doc.text(self.page, PAGE_WIDTH - MARGIN, 36.0, 8.0, Face::Bold, GREY, &title, Align::Right);
        self.doc.line(self.page, [MARGIN, 42.0], [PAGE_WIDTH - MARGIN, 42.0], 0.4, LIGHT);
    }

    /// Room for `h` points, on a new page if this one is full.
    fn need(&mut self, h: f32) {
        if self.y + h > BOTTOM {
            self.new_page();
        }
    }

    fn heading(&mut self, text: &str) {
        self.need(48.0);
        self.y += 14.0;
        self.doc.text(self.page, MARGIN, self.y, 10.5, Face::Bold, ACCENT, text, Align::Left);
        self.y += 4.0;
        self.doc.line(self.page, [MARGIN, self.y], [PAGE_WIDTH - MARGIN, self.y], 0.5, ACCENT);
        self.y += 12.0;
    }

    fn subheading(&mut self, text: &str) {
        self.need(30.0);
        self.y += 4.0;
        self.doc.text(self.page, MARGIN, self.y, 9.0, Face::Bold, BLACK, text, Align::Left);
        self.y += 12.0;
    }

    /// A paragraph, wrapped.
    fn para(&mut self, text: &str, size: f32, colour: Rgb) {
        self.para_at(MARGIN, WIDTH, text, size, Face::Regular, colour);
    }

    fn para_at(&mut self, x: f32, width: f32, text: &str, size: f32, face: Face, colour: Rgb) {
        let lead = size * 1.38;
        for line in self.doc.wrap(text, size, face, width) {
            self.need(lead);
            self.doc.text(self.page, x, self.y, size, face, colour, &line, Align::Left);
            self.y += lead;
        }
    }

    /// A key and its value (wrapped beside it).
    fn kv(&mut self, key: &str, value: &str) {
        self.need(12.0);
        let y = self.y;
        let page = self.page;
        self.doc.text(page, MARGIN, y, 8.5, Face::Regular, GREY, key, Align::Left);
        self.para_at(MARGIN + KEY_WIDTH, WIDTH - KEY_WIDTH, value, 8.5, Face::Regular, BLACK);
        self.y += 1.5;
    }

    /// A table: columns (header, width, alignment), rows of cells (a cell's colour by
    /// `colour(row, column)`); the header is repeated on a new page.
    fn table(
        &mut self,
        columns: &[(&str, f32, Align)],
        rows: &[Vec<String>],
        size: f32,
        colour: &dyn Fn(usize, usize) -> Rgb,
    ) {
        let lead = size * 1.55;
        // A header wider than its column wraps onto more lines.
        let heads: Vec<Vec<String>> =
            columns.iter().map(|(h, w, _)| self.doc.wrap(h, size, Face::Bold, w - 6.0)).collect();
        let head_lines = heads.iter().map(Vec::len).max().unwrap_or(1);
        let header = |l: &mut Self| {
            let mut x = MARGIN;
            for ((_, w, a), lines) in columns.iter().zip(&heads) {
                let at = match a {
                    Align::Left => x + 3.0,
                    Align::Right => x + w - 3.0,
                    Align::Center => x + w / 2.0,
                };
                // Bottom-aligned, so that every header's last line sits on the rule.
                let first = head_lines - lines.len();
                for (k, line) in lines.iter().enumerate() {
                    let y = l.y + (first + k) as f32 * size * 1.2;
                    l.doc.text(l.page, at, y, size, Face::Bold, GREY, line, *a);
                }
                x += w;
            }
            l.y += (head_lines - 1) as f32 * size * 1.2 + 3.0;
            l.doc.line(l.page, [MARGIN, l.y], [MARGIN + columns.iter().map(|c| c.1).sum::<f32>(), l.y], 0.5, GREY);
            l.y += lead - 2.0;
        };
        self.need(lead * 3.0);
        header(self);
        let total: f32 = columns.iter().map(|c| c.1).sum();
        for (r, row) in rows.iter().enumerate() {
            if self.y + lead > BOTTOM {
                self.new_page();
                header(self);
            }
            if r % 2 == 1 {
                self.doc.rect(self.page, MARGIN, self.y - size - 1.5, total, lead, Some([0.955, 0.96, 0.97]), None);
            }
            let mut x = MARGIN;
            for (c, ((_, w, a), cell)) in columns.iter().zip(row).enumerate() {
                let at = match a {
                    Align::Left => x + 3.0,
                    Align::Right => x + w - 3.0,
                    Align::Center => x + w / 2.0,
                };
                self.doc.text(self.page, at, self.y, size, Face::Regular, colour(r, c), cell, *a);
                x += w;
            }
            self.y += lead;
        }
        self.y += 4.0;
    }
}

/// The certificate's PDF.
pub fn render(s: &Subject) -> Result<Vec<u8>, String> {
    let mut l = Layout { doc: Document::new(&format!("Calibration certificate {}", s.number))?, page: 0, y: 0.0, s };
    l.page = l.doc.add_page();
    first_header(&mut l);
    item_method_conditions(&mut l);
    results(&mut l);
    budget(&mut l);
    figures(&mut l);
    conformity(&mut l);
    remarks_traceability_signatures(&mut l);
    footers(&mut l);
    l.doc.finish()
}

fn first_header(l: &mut Layout) {
    let s = l.s;
    let lab = &s.lab.file;
    let mut x = MARGIN;
    if let Some(logo) = &s.lab.logo {
        let (w, h) = (logo.width as f32, logo.height as f32);
        let k = (56.0 / h).min(110.0 / w);
        l.doc.image(l.page, logo.clone(), MARGIN, 40.0, w * k, h * k);
        x += w * k + 12.0;
    }
    // The lab on the left, the title on the right: each keeps to its side.
    let right = PAGE_WIDTH - MARGIN;
    let left_width = right - 190.0 - x;
    let mut y = 52.0;
    for line in l.doc.wrap(lab.name.trim(), 12.5, Face::Bold, left_width) {
        l.doc.text(l.page, x, y, 12.5, Face::Bold, BLACK, &line, Align::Left);
        y += 15.0;
    }
    y -= 3.0;
    for text in lab.address.lines().chain(lab.accreditation.lines()).filter(|t| !t.trim().is_empty()) {
        for line in l.doc.wrap(text.trim(), 8.0, Face::Regular, left_width) {
            l.doc.text(l.page, x, y, 8.0, Face::Regular, GREY, &line, Align::Left);
            y += 10.0;
        }
    }
    l.doc.text(l.page, right, 52.0, 15.0, Face::Bold, ACCENT, "Calibration certificate", Align::Right);
    l.doc.text(l.page, right, 68.0, 10.5, Face::Bold, BLACK, &format!("No. {}", s.number), Align::Right);
    l.doc.text(l.page, right, 80.0, 8.5, Face::Regular, GREY, &format!("issued {}", day(&s.issued)), Align::Right);
    l.y = y.max(92.0) + 4.0;
    l.doc.line(l.page, [MARGIN, l.y], [right, l.y], 1.0, ACCENT);
    l.y += 14.0;
    if let Some(old) = &s.replaces {
        let text = format!(
            "Amended certificate: it replaces certificate {old}, which is withdrawn.{}",
            if s.reason.trim().is_empty() { String::new() } else { format!(" Reason: {}", s.reason.trim()) }
        );
        let lines = l.doc.wrap(&text, 9.0, Face::Bold, WIDTH - 16.0);
        let h = lines.len() as f32 * 12.4 + 8.0;
        l.doc.rect(l.page, MARGIN, l.y - 10.0, WIDTH, h, Some([1.0, 0.96, 0.88]), Some(WARN));
        for line in lines {
            l.doc.text(l.page, MARGIN + 8.0, l.y, 9.0, Face::Bold, BLACK, &line, Align::Left);
            l.y += 12.4;
        }
        l.y += 10.0;
    }
    l.heading("Customer");
    for line in s.customer.split(['\n', ';']).map(str::trim).filter(|t| !t.is_empty()) {
        l.para(line, 9.0, BLACK);
    }
}

fn or_not_recorded(v: &str) -> String {
    if v.trim().is_empty() { "not recorded".into() } else { v.trim().to_string() }
}

/// The file name of a source, without the folders it was in.
fn file_name(source: &str) -> String {
    std::path::Path::new(source).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| source.into())
}

fn item_method_conditions(l: &mut Layout) {
    let r = l.s.result;
    let m = &r.metadata;
    l.heading("Item calibrated");
    l.kv("Instrument", "MEMS inertial measurement unit (IMU)");
    l.kv("Model", &or_not_recorded(&m.device));
    l.kv("Serial number", &or_not_recorded(&m.serial));
    let triads = if r.gyroscope.is_some() { "accelerometer, gyroscope" } else { "accelerometer" };
    l.kv("Triads calibrated", triads);
    let mut input = format!("accelerometer in {}", r.accelerometer.input_units.label());
    if let Some(i) = &r.input {
        input = format!("accelerometer in {}", i.describe());
    }
    if let Some(g) = &r.gyroscope {
        input.push_str(&format!("; gyroscope in {}", g.input_units.label()));
    }
    l.kv("Read as", &input);
    if !m.source.trim().is_empty() {
        l.kv("Recording", &file_name(&m.source));
    }

    l.heading("Method");
    let n = r.poses.len();
    l.para(
        &format!(
            "Multi-position method (Tedaldi, Pretto and Menegatti 2014; Qureshi and Golnaraghi 2017): the IMU was held still in {n} orientations; each still interval is averaged, and the nine parameters of the accelerometer's model f = (K T)⁻¹ (f_m − b) are found by Levenberg–Marquardt so that every calibrated reading has the magnitude of local gravity."
        ),
        8.5,
        BLACK,
    );
    if let Some(g) = &r.gyroscope {
        l.para(
            &format!(
                "The gyroscope's model ω = (K T)⁻¹ (ω_m − b) is fitted so that each turn between poses, integrated, carries one calibrated gravity direction onto the next ({} turns); its bias: {}.",
                g.transitions.len(),
                g.bias_source.describe()
            ),
            8.5,
            BLACK,
        );
    }
    l.y += 3.0;
    l.kv("Procedure", &or_not_recorded(&m.procedure));
    match (&r.estimator.as_deref(), &r.orientations, &r.mount) {
        (Some("vector"), Some(o), Some(q)) => {
            l.kv(
                "Estimator",
                &format!(
                    "vector (f = g·Q u at every pose, the orientations of the list {} matched {}), the norm estimate of the same poses beside it",
                    o.list,
                    if o.matched_by == crate::calib::orientations::Match::Order { "in order" } else { "by nearest direction" }
                ),
            );
            let (roll, pitch, yaw) = (
                with_uncertainty(q.roll, 2.0 * q.sigma.roll),
                with_uncertainty(q.pitch, 2.0 * q.sigma.pitch),
                with_uncertainty(q.yaw, 2.0 * q.sigma.yaw),
            );
            l.kv(
                "Mount",
                &format!(
                    "fixture to sensor, Q = R_z(yaw) R_y(pitch) R_x(roll): roll {} ± {} mrad, pitch {} ± {} mrad, yaw {} ± {} mrad (U, k = 2, from the fit alone)",
                    roll.0, roll.1, pitch.0, pitch.1, yaw.0, yaw.1
                ),
            );
        }
        _ => l.kv("Estimator", "norm of the specific force (‖f‖ = g at every pose)"),
    }
    l.kv("Poses", &n.to_string());
    l.kv("Operator", &or_not_recorded(&m.operator));
    l.kv(
        "Software",
        &format!("{} (the fit); certificate by plumb {}", or_not_recorded(&m.software), env!("CARGO_PKG_VERSION")),
    );

    l.heading("Dates and conditions");
    let calibrated = if m.calibrated.is_empty() { &m.created } else { &m.calibrated };
    l.kv("Date of calibration", &calibrated.replace('T', " ").replace('Z', " UTC"));
    l.kv("Date of issue", day(&l.s.issued));
    let temperature = match &r.conditions {
        Some(c) => {
            let [lo, hi] = c.imu_temperature_c;
            format!("{lo:.1} to {hi:.1} °C (the IMU's own sensor, over the poses)")
        }
        None => "not measured (the recording has no temperature)".into(),
    };
    l.kv("IMU temperature", &temperature);
    let (ug, _) = crate::calib::uncertainty::gravity_u(&r.gravity);
    l.kv("Local gravity", &format!("{}; standard uncertainty {} m/s²", r.gravity.describe(), two_digits(ug)));
}

fn verdict_colour(v: Option<crate::calib::conformity::Verdict>) -> Rgb {
    use crate::calib::conformity::Verdict;
    match v {
        Some(Verdict::Pass) => OK,
        Some(Verdict::Conditional) => WARN,
        Some(Verdict::Fail) => BAD,
        _ => GREY,
    }
}

fn results(l: &mut Layout) {
    let r = l.s.result;
    l.heading("Results");
    let judged = r.conformity.is_some();
    for (triad, title, model) in [
        (
            "accelerometer",
            "Accelerometer",
            "f = (K T)⁻¹ (f_m − b); K = diag(sx, sy, sz); T = [[1, −a_yz, a_zy], [0, 1, −a_zx], [0, 0, 1]]; f in m/s².",
        ),
        (
            "gyroscope",
            "Gyroscope",
            "ω = (K T)⁻¹ (ω_m − b); K = diag(sx, sy, sz); T = [[1, −a_yz, a_zy], [a_xz, 1, −a_zx], [−a_xy, a_yx, 1]]; ω in rad/s.",
        ),
    ] {
        let rows = triad_rows(l.s, triad);
        if rows.is_empty() {
            continue;
        }
        // A triad's table starts on the page that holds it whole.
        l.need(60.0 + rows.len() as f32 * 8.5 * 1.55);
        l.subheading(title);
        l.para(model, 7.5, GREY);
        l.y += 2.0;
        let mut columns = vec![
            ("parameter", 90.0, Align::Left),
            ("value", 110.0, Align::Right),
            ("U (k = 2)", 100.0, Align::Right),
            ("unit", 100.0, Align::Left),
        ];
        if judged {
            columns.push(("verdict", 99.0, Align::Left));
        }
        let cells: Vec<Vec<String>> = rows
            .iter()
            .map(|row| {
                let mut c = vec![row.name.to_string(), row.value.clone(), row.expanded.clone(), row.unit.to_string()];
                if judged {
                    c.push(row.verdict.map(|v| v.word().to_string()).unwrap_or_else(|| "—".into()));
                }
                c
            })
            .collect();
        let colour = |i: usize, c: usize| if c == 4 { verdict_colour(rows[i].verdict) } else { BLACK };
        l.table(&columns, &cells, 8.5, &colour);
        if triad == "accelerometer" {
            let g = r.gravity.value;
            l.para(
                &format!(
                    "RMS of ‖f‖ − g over the {} poses: {:.3} mg before calibration, {:.4} mg after. Biases in mg of the gravity used; misalignments in mrad, signs as in T.",
                    r.poses.len(),
                    mg(r.fit.rms_before, g),
                    mg(r.fit.rms_after, g)
                ),
                7.5,
                GREY,
            );
        } else if let Some(gy) = &r.gyroscope {
            l.para(
                &format!(
                    "Direction after each turn, RMS: {:.3}° before calibration, {:.3}° after.",
                    gy.fit.rms_before_deg, gy.fit.rms_after_deg
                ),
                7.5,
                GREY,
            );
        }
        l.y += 4.0;
    }
    l.para(
        "The expanded uncertainty U is the combined standard uncertainty u multiplied by the coverage factor k = 2, which for a normal distribution corresponds to a coverage probability of about 95 % (GUM, JCGM 100:2008). Each value is given to the digits its U supports; U is rounded up to two significant digits.",
        8.0,
        BLACK,
    );
}

fn budget(l: &mut Layout) {
    l.heading("Uncertainty budget");
    l.para(
        "Standard uncertainties of each contribution, in the parameter's unit above; they are independent and combine in quadrature into u; U = 2u.",
        8.0,
        BLACK,
    );
    let mut notes: Vec<String> = Vec::new();
    for (triad, title, source) in [
        ("accelerometer", "Accelerometer", l.s.result.accelerometer.uncertainty.as_ref()),
        ("gyroscope", "Gyroscope", l.s.result.gyroscope.as_ref().and_then(|g| g.uncertainty.as_ref())),
    ] {
        let rows = triad_rows(l.s, triad);
        if rows.is_empty() || source.is_none() {
            continue;
        }
        for t in source.into_iter().flat_map(|u| u.values()).flat_map(|p| &p.budget) {
            if !notes.iter().any(|n| short_name(n) == short_name(&t.name)) {
                notes.push(t.name.clone());
            }
        }
        let mut terms: Vec<String> = Vec::new();
        for row in &rows {
            for (name, _) in &row.budget {
                if !terms.contains(name) {
                    terms.push(name.clone());
                }
            }
        }
        l.need(40.0 + rows.len() as f32 * 8.0 * 1.55);
        l.subheading(title);
        let term_width = ((WIDTH - 70.0 - 2.0 * 66.0) / terms.len().max(1) as f32).min(110.0);
        let mut columns: Vec<(&str, f32, Align)> = vec![("parameter", 70.0, Align::Left)];
        for t in &terms {
            columns.push((t.as_str(), term_width, Align::Right));
        }
        columns.push(("u", 66.0, Align::Right));
        columns.push(("U (k = 2)", 66.0, Align::Right));
        let cells: Vec<Vec<String>> = rows
            .iter()
            .map(|row| {
                let mut c = vec![row.name.to_string()];
                for t in &terms {
                    c.push(row.budget.iter().find(|(n, _)| n == t).map(|(_, u)| two_digits(*u)).unwrap_or_default());
                }
                c.push(two_digits(row.u));
                c.push(two_digits(row.big_u));
                c
            })
            .collect();
        l.table(&columns, &cells, 8.0, &|_, _| BLACK);
    }
    for n in &notes {
        let (name, rest) = n.split_once(':').unwrap_or((n, ""));
        l.para(&format!("{}: {}", name.trim(), rest.trim()), 7.5, GREY);
    }
}

fn figures(l: &mut Layout) {
    let r = l.s.result;
    if r.poses.is_empty() {
        return;
    }
    let h = 190.0;
    l.need(h + 60.0);
    l.heading("Pose coverage and residuals");
    let top = l.y;
    let g = r.gravity.value;
    let after: Vec<f64> = r.poses.iter().map(|p| mg(p.residual, g)).collect();
    let before: Vec<f64> = r.poses.iter().map(|p| mg(p.residual_before, g)).collect();
    let max_after = after.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-9);
    // The sphere: each pose's calibrated up direction, upper and lower hemispheres seen
    // from +z and from −z, coloured by |‖f‖ − g| after calibration.
    let radius = 58.0;
    let centres = [[MARGIN + radius + 4.0, top + radius + 14.0], [MARGIN + 3.0 * radius + 34.0, top + radius + 14.0]];
    for (k, (c, label)) in
        centres.iter().zip(["upper hemisphere (z ≥ 0), from +z", "lower hemisphere, from −z"]).enumerate()
    {
        l.doc.circle(l.page, *c, radius, Some([0.975, 0.978, 0.985]), Some(GREY));
        for ring in [radius * (30f32.to_radians().cos()), radius * (60f32.to_radians().cos())] {
            l.doc.circle(l.page, *c, ring, None, Some(LIGHT));
        }
        l.doc.line(l.page, [c[0] - radius, c[1]], [c[0] + radius, c[1]], 0.4, LIGHT);
        l.doc.line(l.page, [c[0], c[1] - radius], [c[0], c[1] + radius], 0.4, LIGHT);
        let x_label = if k == 0 { c[0] + radius + 2.0 } else { c[0] - radius - 2.0 };
        let x_align = if k == 0 { Align::Left } else { Align::Right };
        l.doc.text(l.page, x_label, c[1] + 3.0, 7.0, Face::Regular, GREY, "+x", x_align);
        l.doc.text(l.page, c[0], c[1] - radius - 3.0, 7.0, Face::Regular, GREY, "+y", Align::Center);
        l.doc.text(l.page, c[0], c[1] + radius + 11.0, 7.0, Face::Regular, GREY, label, Align::Center);
    }
    for (p, res) in r.poses.iter().zip(&after) {
        let f = r.accelerometer.params.apply(p.mean);
        let u = crate::calib::plan::normalize(f);
        let (c, x) = if u[2] >= 0.0 { (centres[0], u[0]) } else { (centres[1], -u[0]) };
        let at = [c[0] + radius * x as f32, c[1] - radius * u[1] as f32];
        let t = (res.abs() / max_after).clamp(0.0, 1.0) as f32;
        let colour = [0.16 + 0.80 * t, 0.38 + 0.50 * t, 0.80 - 0.70 * t];
        l.doc.circle(l.page, at, 3.6, Some(colour), Some([0.2, 0.2, 0.25]));
    }
    l.doc.text(
        l.page,
        MARGIN,
        top + 2.0 * radius + 38.0,
        7.0,
        Face::Regular,
        GREY,
        &format!("Colour: |‖f‖ − g| after calibration, blue 0 to yellow {max_after:.3} mg."),
        Align::Left,
    );
    // The residuals per pose, before and after, each on its own scale.
    let x0 = MARGIN + 4.0 * radius + 62.0;
    let w = PAGE_WIDTH - MARGIN - x0;
    bars(l, x0, top + 4.0, w, 72.0, &before, GREY, "‖f‖ − g per pose before calibration, mg");
    bars(l, x0, top + 104.0, w, 72.0, &after, [0.90, 0.49, 0.13], "after calibration, mg");
    l.y = top + h + 10.0;
}

/// A bar per pose of `values` in the box at (x, y), w × h, with its scale and title.
#[allow(clippy::too_many_arguments)]
fn bars(l: &mut Layout, x: f32, y: f32, w: f32, h: f32, values: &[f64], colour: Rgb, title: &str) {
    let page = l.page;
    l.doc.text(page, x, y + 2.0, 7.5, Face::Bold, BLACK, title, Align::Left);
    let (top, plot_h) = (y + 10.0, h - 10.0);
    let left = x + 34.0;
    let plot_w = w - 36.0;
    let max = values.iter().filter(|v| v.is_finite()).fold(0.0f64, |a, b| a.max(b.abs())).max(1e-9);
    let mid = top + plot_h / 2.0;
    l.doc.rect(page, left, top, plot_w, plot_h, None, Some(LIGHT));
    l.doc.line(page, [left, mid], [left + plot_w, mid], 0.5, GREY);
    for (v, at) in [(max, top), (0.0, mid), (-max, top + plot_h)] {
        let label = if v == 0.0 { "0".to_string() } else { format!("{v:+.*}", if max < 1.0 { 3 } else { 1 }) };
        l.doc.text(page, left - 3.0, at + 2.5, 6.5, Face::Regular, GREY, &label, Align::Right);
    }
    let n = values.len().max(1) as f32;
    let bw = (plot_w / n * 0.7).max(0.6);
    for (i, v) in values.iter().enumerate() {
        if !v.is_finite() {
            continue;
        }
        let cx = left + (i as f32 + 0.5) * plot_w / n;
        let bh = (*v / max) as f32 * plot_h / 2.0;
        let (ty, hh) = if bh >= 0.0 { (mid - bh, bh) } else { (mid, -bh) };
        l.doc.rect(page, cx - bw / 2.0, ty, bw, hh.max(0.3), Some(colour), None);
    }
    l.doc.text(page, left, top + plot_h + 8.0, 6.5, Face::Regular, GREY, "pose 1", Align::Left);
    l.doc.text(
        page,
        left + plot_w,
        top + plot_h + 8.0,
        6.5,
        Face::Regular,
        GREY,
        &format!("{}", values.len()),
        Align::Right,
    );
}

fn conformity(l: &mut Layout) {
    use crate::calib::conformity::Verdict;
    let Some(c) = &l.s.result.conformity else { return };
    l.heading("Statement of conformity");
    let judged = c.judgements.iter().filter(|j| j.verdict != Verdict::NotJudged).count();
    let (pass, cond, fail) = (c.count(Verdict::Pass), c.count(Verdict::Conditional), c.count(Verdict::Fail));
    let outcome = if fail > 0 {
        format!("does not conform: {fail} of the {judged} parameters judged fail")
    } else if cond > 0 {
        format!(
            "conforms conditionally: {pass} of the {judged} parameters judged pass and {cond} lie within U of their limit"
        )
    } else {
        format!("conforms: all {judged} parameters judged pass")
    };
    l.para(
        &format!(
            "Against the specification of the model {} ({}), the item {outcome}.{}",
            c.model,
            file_name(&c.spec_file),
            match c.unjudged() {
                0 => String::new(),
                n => format!(" {n} parameters with a limit could not be judged (raw counts) and are not covered."),
            }
        ),
        8.5,
        BLACK,
    );
    l.kv("Decision rule", &c.rule);
    for j in c.judgements.iter().filter(|j| matches!(j.verdict, Verdict::Fail | Verdict::Conditional)) {
        l.kv(&format!("{} {}", j.triad, j.param), &{
            let (x, u) = with_uncertainty(j.deviation, j.expanded);
            format!("{}: deviation {x} ± {u} {} against the limit {} {}", j.verdict.word(), j.unit, j.limit, j.unit)
        });
    }
}

fn remarks_traceability_signatures(l: &mut Layout) {
    let r = l.s.result;
    let warnings: Vec<&String> = r.warnings.iter().chain(r.gyroscope.iter().flat_map(|g| g.warnings.iter())).collect();
    l.heading("Remarks");
    if warnings.is_empty() {
        l.para("Every parameter is well determined by these poses; the fit gave no warning.", 8.5, BLACK);
    }
    for w in warnings {
        l.para(&format!("• {w}"), 8.5, BLACK);
    }
    // What the reading of the recording assumed (a unit guessed, standard gravity, …): a
    // certificate states it, with the recording named by its file name only.
    let files: Vec<&str> = std::iter::once(r.metadata.source.as_str())
        .chain(r.input.as_ref().and_then(|i| i.gyro_file.as_deref()))
        .filter(|f| !f.is_empty())
        .collect();
    let notices: Vec<String> = r
        .notices
        .iter()
        .chain(r.gyroscope.iter().flat_map(|g| g.notices.iter()))
        .map(|n| files.iter().fold(n.clone(), |n, f| n.replace(f, &file_name(f))))
        .collect();
    if !notices.is_empty() {
        l.y += 2.0;
        l.para("How the recording was read (as Plumb states it):", 8.5, BLACK);
        for n in &notices {
            l.para(&format!("• {n}"), 8.0, GREY);
        }
    }
    l.para(
        "The results relate only to the item calibrated, at the time and in the conditions of the calibration.",
        8.5,
        BLACK,
    );

    l.heading("Traceability");
    let default = format!(
        "The multi-position method takes local gravity as its reference: the scales are traceable to the SI through the value of g used, {}, whose uncertainty is in the budget; the misalignments and the accelerometer's biases follow from the same reference, and the gyroscope's scales from the IMU's own clock and the gravity directions between poses.",
        r.gravity.describe()
    );
    let text = l.s.lab.file.traceability.clone().unwrap_or(default);
    l.para(&text, 8.5, BLACK);

    l.heading("Signatures");
    l.need(70.0);
    let y = l.y + 30.0;
    let half = WIDTH / 2.0;
    let (who, title) = match &l.s.lab.file.signatory {
        Some(s) => (s.name.clone(), s.title.clone()),
        None => (String::new(), String::new()),
    };
    for (k, (role, name, title)) in [
        ("Calibrated by", or_not_recorded(&r.metadata.operator), String::new()),
        ("Approved by", if who.is_empty() { "name".into() } else { who }, title),
    ]
    .into_iter()
    .enumerate()
    {
        let x = MARGIN + k as f32 * half;
        l.doc.text(l.page, x, l.y, 8.0, Face::Regular, GREY, role, Align::Left);
        l.doc.line(l.page, [x, y], [x + half - 24.0, y], 0.5, GREY);
        l.doc.text(l.page, x, y + 11.0, 8.5, Face::Regular, BLACK, &name, Align::Left);
        if !title.is_empty() {
            l.doc.text(l.page, x, y + 22.0, 8.0, Face::Regular, GREY, &title, Align::Left);
        }
    }
    l.y = y + 30.0;
}

fn footers(l: &mut Layout) {
    let n = l.doc.page_count();
    let lab = l.s.lab.file.name.trim().to_string();
    for page in 0..n {
        let y = PAGE_HEIGHT - 40.0;
        l.doc.line(page, [MARGIN, y - 11.0], [PAGE_WIDTH - MARGIN, y - 11.0], 0.4, LIGHT);
        l.doc.text(page, MARGIN, y, 7.5, Face::Bold, BLACK, &format!("Certificate {}", l.s.number), Align::Left);
        l.doc.text(
            page,
            PAGE_WIDTH - MARGIN,
            y,
            7.5,
            Face::Bold,
            BLACK,
            &format!("page {} of {n}", page + 1),
            Align::Right,
        );
        l.doc.text(
            page,
            MARGIN,
            y + 10.0,
            6.5,
            Face::Regular,
            GREY,
            &format!(
                "This certificate shall not be reproduced other than in full without the written approval of {lab}."
            ),
            Align::Left,
        );
    }
}
