//! The lines before the data: comments, metadata, a header; what they say decides the layout.

use super::*;

/// Where the header phase is.
pub(super) struct HeaderState<'o> {
    pub(super) options: &'o ReadOptions,
    pub(super) name: String,
    pub(super) delim: Option<Delimiter>,
    pub(super) header: Option<Vec<String>>,
    pub(super) header_seen: bool,
    pub(super) meta_rate: Option<f64>,
    pub(super) notices: Vec<String>,
    pub(super) values: Vec<f64>,
    pub(super) ranges: Vec<(usize, usize)>,
    /// Gyroscope units a comment line of the file states.
    pub(super) declared_gyro_units: Option<GyroUnits>,
    /// The magnetometer's units as a comment line states them (Plumb's own recordings).
    pub(super) declared_mag_units: Option<crate::calib::mag::MagUnits>,
    /// The accelerometer's units, as Plumb's own files say them in their comment line.
    pub(super) declared_acc_units: Option<Units>,
    /// An Xsens MT Manager export (its `//` header or its column names say so).
    pub(super) xsens: bool,
    /// The time column is SampleTimeFine.
    pub(super) stf: bool,
    /// The file has a magnetometer and no accelerometer: the field's columns fill the
    /// triad's slots and are moved to the magnetometer once read.
    pub(super) mag_only: bool,
    /// The time unit a comment line states (Plumb's own files: "time in s").
    pub(super) declared_time_unit: Option<f64>,
    /// A `#` comment line that reads as a header, and how many such lines there were: the
    /// only header-like line of a file is its header (EuRoC's `#timestamp [ns],w_RS_S_x…`).
    pub(super) comment_header: Option<(usize, Vec<u8>)>,
    pub(super) comment_headers: usize,
    /// Where each role and unit came from, for the reading.
    pub(super) evidence: Evidence,
    /// The time unit told from the values (their rate or their size), when none was stated.
    pub(super) time_guess: Option<String>,
    /// The notices that say what rests on a guess (also in `notices`): the reading's own.
    pub(super) guesses: Vec<String>,
}

/// What the lines before the data said, and where each decision came from.
#[derive(Debug, Default, Clone)]
pub(super) struct Evidence {
    /// The header names in force, as written.
    pub(super) names: Option<Vec<String>>,
    /// The role each named column has.
    pub(super) roles: Vec<Role>,
    /// The header was a `#` comment line.
    pub(super) comment_header: bool,
    /// The axes were taken by position (no header names them).
    pub(super) positional: bool,
    /// The time unit and where it was stated; `None`: to be told from the values.
    pub(super) time_unit: Option<(f64, String)>,
    /// The accelerometer's unit as the header states it.
    pub(super) acc_units: Option<(Units, String)>,
    /// The gyroscope's unit as the header states it.
    pub(super) gyro_units: Option<(GyroUnits, String)>,
    /// The magnetometer's unit as the header states it.
    pub(super) mag_units: Option<(crate::calib::mag::MagUnits, String)>,
    /// Fields in the first data row.
    pub(super) n_fields: usize,
}

/// What a line before the data decided.
pub(super) enum HeaderStep {
    /// Not yet: a comment, metadata or a header.
    More,
    /// The layout is known; `data` says the line itself is the first data row.
    Layout { layout: Layout, delim: Delimiter, data: bool },
}

impl HeaderState<'_> {
    /// Say something that rests on a guess: a notice, and one of the reading's guesses.
    pub(super) fn guess(&mut self, notice: String) {
        self.guesses.push(notice.clone());
        self.notices.push(notice);
    }

    pub(super) fn at(&self, line: usize, column: usize, message: String) -> ReadError {
        ReadError::At { path: self.name.clone(), line, column, message }
    }

    pub(super) fn line(&mut self, line_no: usize, line: &[u8]) -> Result<HeaderStep, ReadError> {
        if line.len() > MAX_LINE_BYTES {
            return Err(self.at(line_no, 1, too_long_message()));
        }
        let trimmed = line.trim_ascii();
        if trimmed.first() == Some(&b'#') {
            // Plumb's own files say their gyroscope's units in the comment line.
            let text = String::from_utf8_lossy(trimmed);
            for (said, units) in [
                ("angular rate in rad/s", GyroUnits::Rad),
                ("angular rate in °/s", GyroUnits::Deg),
                ("angular rate in deg/s", GyroUnits::Deg),
                ("angular rate in counts", GyroUnits::Raw),
            ] {
                if text.contains(said) {
                    self.declared_gyro_units = Some(units);
                }
            }
            if let Some(at) = text.find("magnetic field in ") {
                let word: String = text[at + "magnetic field in ".len()..]
                    .chars()
                    .take_while(|c| !matches!(c, ';' | ' ' | ','))
                    .collect();
                if let Some(u) = crate::calib::mag::MagUnits::parse(&word) {
                    self.declared_mag_units = Some(u);
                }
            }
            // The first statement of the acceleration's units wins ("acceleration in m/s^2
            // (device units: raw counts …)" is m/s²).
            if let Some(at) = text.find("acceleration in ") {
                let rest = &text[at + "acceleration in ".len()..];
                let units = [
                    ("m/s^2", Units::Mps2),
                    ("m/s²", Units::Mps2),
                    ("raw counts", Units::Raw),
                    ("counts", Units::Raw),
                    ("g", Units::G),
                ]
                .into_iter()
                .find(|(w, _)| rest.starts_with(w) && !rest[w.len()..].starts_with(|c: char| c.is_alphanumeric()));
                if let Some((_, u)) = units {
                    self.declared_acc_units.get_or_insert(u);
                }
            }
            if let Some(at) = text.find("time in ") {
                let unit: String = text[at + "time in ".len()..].chars().take_while(|c| c.is_alphanumeric()).collect();
                if let Some(f) = time_unit_factor(&unit) {
                    self.declared_time_unit = Some(f);
                }
            }
            self.note_comment_header(line_no, trimmed);
        }
        if let Some(comment) = trimmed.strip_prefix(b"//") {
            self.mt_manager_comment(&String::from_utf8_lossy(comment));
        }
        if trimmed.is_empty() || trimmed[0] == b'#' || trimmed.starts_with(b"//") {
            return Ok(HeaderStep::More);
        }
        let d = *self.delim.get_or_insert_with(|| Delimiter::detect(trimmed));
        let mut ranges = std::mem::take(&mut self.ranges);
        ranges.clear();
        split_fields(line, d, |a, b| ranges.push((a, b)));
        let result = self.fields(line_no, line, trimmed, d, &ranges);
        self.ranges = ranges;
        result
    }

    /// Remember a `#` line that reads as a header (it names x, y, z columns).
    fn note_comment_header(&mut self, line_no: usize, trimmed: &[u8]) {
        let content = trimmed.iter().position(|b| *b != b'#').map(|i| &trimmed[i..]).unwrap_or(&[]).trim_ascii();
        if content.is_empty() {
            return;
        }
        let d = Delimiter::detect(content);
        let mut ranges = Vec::new();
        split_fields(content, d, |a, b| ranges.push((a, b)));
        let names: Vec<&[u8]> = ranges.iter().map(|&(a, b)| &content[a..b]).collect();
        if names.len() >= 3 && names.iter().all(|n| parse_number(n).is_err()) && header_roles(&names).acc.is_some() {
            self.comment_headers += 1;
            self.comment_header = Some((line_no, content.to_vec()));
        }
    }

    /// A `//` line of an MT Manager export: `// Update Rate: 100.0Hz` (older exports) or the
    /// `// Device information:` block of newer ones, whose rate lines are read the same way.
    pub(super) fn mt_manager_comment(&mut self, text: &str) {
        let t = text.trim();
        let lower = t.to_ascii_lowercase();
        if ["mt manager", "update rate", "device information", "deviceid", "filter profile", "xda version"]
            .iter()
            .any(|m| lower.contains(m))
        {
            self.xsens = true;
        }
        if let Some((key, value)) = t.split_once(':') {
            let key = key.to_ascii_lowercase();
            let number: String =
                value.trim().chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect::<String>();
            if (key.contains("update rate") || key.contains("output rate") || key.contains("sample rate"))
                && value.to_ascii_lowercase().contains("hz")
                && let Ok(hz) = number.parse::<f64>()
                && hz > 0.0
            {
                self.meta_rate = Some(hz);
            }
        }
    }

    pub(super) fn fields(
        &mut self,
        line_no: usize,
        line: &[u8],
        trimmed: &[u8],
        d: Delimiter,
        ranges: &[(usize, usize)],
    ) -> Result<HeaderStep, ReadError> {
        let o = self.options;
        self.values.clear();
        let mut all_numeric = true;
        for &(a, b) in ranges {
            match parse_field(&line[a..b], d.decimal_comma()) {
                Ok(v) => self.values.push(v),
                Err(_) => {
                    all_numeric = false;
                    break;
                }
            }
        }
        if !all_numeric {
            let names: Vec<&[u8]> = ranges.iter().map(|&(a, b)| &line[a..b]).collect();
            let header_delim = Delimiter::detect(trimmed);
            if !self.header_seen {
                let h = header_roles(&names);
                // Explicit columns make any line wide enough a header; otherwise it must name x, y, z.
                let mut acc = match o.acc_cols {
                    Some(a) => (names.len() > a.iter().copied().max().unwrap_or(0)).then_some(a),
                    None => h.acc,
                };
                // A magnetometer and no accelerometer (PX4's `mx,my,mz`): read the field alone.
                let mag_named = if o.no_mag { None } else { o.mag_cols.or(h.mag) };
                if acc.is_none()
                    && o.acc_cols.is_none()
                    && h.gyro.is_none()
                    && let Some(m) = mag_named
                {
                    self.mag_only = true;
                    acc = Some(m);
                }
                if let Some(acc) = acc {
                    self.header_seen = true;
                    self.xsens |= h.xsens;
                    self.stf = h.stf;
                    let gyro = if o.no_gyro { None } else { o.gyro_cols.or(h.gyro) };
                    let written: Vec<String> = names.iter().map(|n| show(n)).collect();
                    if let Some((c, Some(f))) = h.time {
                        self.evidence.time_unit = Some((f, format!("the header '{}'", written[c])));
                    }
                    let at = |m: String| self.at(line_no, 1, m);
                    self.evidence.acc_units =
                        triad_unit(&written, &h.units, acc, "acceleration", acc_unit_of).map_err(at)?;
                    if let Some(g) = gyro {
                        let at = |m: String| self.at(line_no, 1, m);
                        self.evidence.gyro_units =
                            triad_unit(&written, &h.units, g, "rate of turn", gyro_unit_of).map_err(at)?;
                    }
                    let mag = if self.mag_only { None } else { mag_named };
                    if let Some(m) = if self.mag_only { Some(acc) } else { mag } {
                        let at = |m: String| self.at(line_no, 1, m);
                        self.evidence.mag_units =
                            triad_unit(&written, &h.units, m, "magnetic field", mag_unit_of).map_err(at)?;
                        // MT Manager writes the MTi's MagneticField in its arbitrary units
                        // (normalised to the field where it was calibrated: about 1), never a
                        // physical unit: read as such, not guessed from the radius (1 would
                        // read as a gauss).
                        if self.xsens && self.evidence.mag_units.is_none() {
                            self.evidence.mag_units = Some((
                                crate::calib::mag::MagUnits::Raw,
                                "'Mag_X' of an MT Manager export (the MTi's arbitrary units)".into(),
                            ));
                        }
                    }
                    self.evidence.names = Some(written);
                    self.evidence.n_fields = names.len();
                    self.evidence.roles = h.roles.clone();
                    let layout =
                        Layout { time: h.time.map(|(c, f)| (c, f.unwrap_or(1.0))), acc, gyro, temp: h.temp, mag };
                    // A magnetometer alone: its columns (--mag-cols or its names) are the triad's.
                    let alone;
                    let o = if self.mag_only {
                        alone = ReadOptions { mag_cols: None, ..o.clone() };
                        &alone
                    } else {
                        o
                    };
                    let layout = apply_overrides(layout, o, names.len()).map_err(|m| self.at(line_no, 1, m))?;
                    return Ok(HeaderStep::Layout { layout, delim: header_delim, data: false });
                }
                if names.len() >= 3 && h.roles.iter().any(|r| !matches!(r, Role::Other)) {
                    // A header whose axis names we do not know: remember it to choose by position.
                    self.header_seen = true;
                    self.header = Some(names.iter().map(|n| String::from_utf8_lossy(n).into_owned()).collect());
                    self.delim = Some(header_delim);
                    return Ok(HeaderStep::More);
                }
            }
            if let Some(r) = metadata_rate(&names) {
                self.meta_rate = Some(r);
            }
            if o.time_col.is_some() || o.acc_cols.is_some() {
                // With explicit columns any non-numeric line before the data is a header or metadata.
                self.header_seen = self.header_seen || names.len() >= 3;
            }
            if self.header.is_none() {
                self.delim = None; // metadata lines may use another delimiter than the data
            }
            return Ok(HeaderStep::More);
        }
        // First data row without a recognised header: the only header-like comment line is the header.
        if !self.header_seen
            && self.comment_headers == 1
            && let Some((at, content)) = self.comment_header.take()
        {
            let hd = Delimiter::detect(&content);
            let mut hr = Vec::new();
            split_fields(&content, hd, |a, b| hr.push((a, b)));
            if let HeaderStep::Layout { layout, delim, .. } = self.fields(at, &content, &content, hd, &hr)? {
                self.evidence.comment_header = true;
                self.evidence.n_fields = ranges.len();
                let _ = delim;
                return Ok(HeaderStep::Layout { layout, delim: d, data: true });
            }
        }
        let n = self.values.len();
        self.evidence.n_fields = n;
        let layout = self.positional(line_no, n)?;
        let layout = apply_overrides(layout, o, n).map_err(|m| self.at(line_no, 1, m))?;
        Ok(HeaderStep::Layout { layout, delim: d, data: true })
    }

    /// Columns by position, for a first data row of `n` numbers with no recognised header.
    pub(super) fn positional(&mut self, line_no: usize, n: usize) -> Result<Layout, ReadError> {
        let o = self.options;
        let name = self.name.clone();
        if let Some(acc) = o.acc_cols {
            let time = o.time_col.map(|t| (t, 1.0));
            let gyro = if o.no_gyro { None } else { o.gyro_cols };
            let mag = if o.no_mag { None } else { o.mag_cols };
            return Ok(Layout { time, acc, gyro, temp: None, mag });
        }
        if let Some(header) = self.header.clone() {
            // Skip the columns the header names as time, temperature or a counter.
            let names: Vec<&[u8]> = header.iter().map(|s| s.as_bytes()).collect();
            let h = header_roles(&names);
            let free: Vec<usize> = (0..n.min(h.roles.len()))
                .filter(|&i| !matches!(h.roles[i], Role::Time(_) | Role::Temp | Role::Counter | Role::Mag(_)))
                .collect();
            let [x, y, z, ..] = free[..] else {
                return Err(self.at(
                    line_no,
                    1,
                    format!(
                        "the header names no x, y, z acceleration columns and leaves fewer than 3 others ({}): give --acc-cols X,Y,Z",
                        header.join(", ")
                    ),
                ));
            };
            self.evidence.positional = true;
            self.evidence.names = Some(header.clone());
            self.evidence.roles = h.roles.clone();
            if let Some((c, Some(f))) = h.time {
                self.evidence.time_unit = Some((f, format!("the header '{}'", header[c])));
            }
            let mut layout = Layout {
                time: h.time.map(|(c, f)| (c, f.unwrap_or(1.0))),
                acc: [x, y, z],
                gyro: None,
                temp: h.temp,
                mag: None,
            };
            if !o.no_gyro
                && let [_, _, _, gx, gy, gz, ..] = free[..]
            {
                layout.gyro = o.gyro_cols.or(Some([gx, gy, gz]));
            }
            let col = |i: usize| format!("'{}' (column {i})", header.get(i).map(String::as_str).unwrap_or("?"));
            let mut said = format!(
                "{name}: the header's axis names are not recognised; columns chosen by position: x = {}, y = {}, z = {}",
                col(x),
                col(y),
                col(z)
            );
            if let Some(g) = layout.gyro {
                said += &format!(", gyroscope x, y, z = {}, {}, {}", col(g[0]), col(g[1]), col(g[2]));
            }
            if let Some((t, _)) = layout.time {
                said += &format!(", time = {}", col(t));
            }
            said += " (columns counted from 0, as --acc-cols/--gyro-cols/--time-col count; use them otherwise)";
            self.guess(said);
            return Ok(layout);
        }
        self.evidence.positional = true;
        match n {
            3 => {
                self.guess(format!("{name}: no header; reading columns 0, 1, 2 as x, y, z (counted from 0, as --acc-cols counts; use it otherwise)"));
                Ok(Layout::acc_only(None, [0, 1, 2]))
            }
            4..=6 => {
                self.guess(format!("{name}: no header; reading column 0 as time and columns 1, 2, 3 as x, y, z (counted from 0, as --time-col/--acc-cols count; use them otherwise)"));
                Ok(Layout::acc_only(Some((0, 1.0)), [1, 2, 3]))
            }
            10 if !o.no_mag => {
                let gyro = if o.no_gyro { None } else { Some(o.gyro_cols.unwrap_or([4, 5, 6])) };
                let mag = Some(o.mag_cols.unwrap_or([7, 8, 9]));
                self.guess(format!(
                    "{name}: no header, 10 numbers a row; reading column 0 as time, columns 1, 2, 3 as acceleration x, y, z{}, columns 7, 8, 9 as magnetometer x, y, z (counted from 0, as --time-col/--acc-cols/--gyro-cols/--mag-cols count; use them, or --no-mag, otherwise)",
                    if gyro.is_some() { ", columns 4, 5, 6 as gyroscope x, y, z" } else { "" }
                ));
                Ok(Layout { time: Some((0, 1.0)), acc: [1, 2, 3], gyro, temp: None, mag })
            }
            n if n >= 7 => {
                let gyro = if o.no_gyro { None } else { Some(o.gyro_cols.unwrap_or([4, 5, 6])) };
                self.guess(format!(
                    "{name}: no header; reading column 0 as time, columns 1, 2, 3 as acceleration x, y, z{} (counted from 0, as --time-col/--acc-cols/--gyro-cols count; use them otherwise)",
                    if gyro.is_some() { " and columns 4, 5, 6 as gyroscope x, y, z" } else { "" }
                ));
                Ok(Layout { time: Some((0, 1.0)), acc: [1, 2, 3], gyro, temp: None, mag: None })
            }
            _ => Err(self.at(line_no, 1, format!("a data row needs at least 3 numbers (x, y, z), this one has {n}"))),
        }
    }
}

pub(super) fn apply_overrides(mut l: Layout, options: &ReadOptions, n_fields: usize) -> Result<Layout, String> {
    if let Some(acc) = options.acc_cols {
        l.acc = acc;
    }
    if let Some(g) = options.gyro_cols
        && !options.no_gyro
    {
        l.gyro = Some(g);
    }
    if options.no_gyro {
        l.gyro = None;
    }
    if let Some(m) = options.mag_cols
        && !options.no_mag
    {
        l.mag = Some(m);
    }
    if options.no_mag {
        l.mag = None;
    }
    if let Some(t) = options.time_col {
        l.time = Some((t, l.time.map(|x| x.1).unwrap_or(1.0)));
    }
    if let (Some(f), Some(t)) = (options.time_unit, l.time.as_mut()) {
        t.1 = f;
    }
    if options.no_time {
        l.time = None;
    }
    let mut roles: Vec<(usize, String)> = Vec::new();
    const XYZ: [&str; 3] = ["x", "y", "z"];
    roles.extend(l.time.iter().map(|t| (t.0, "time".to_string())));
    roles.extend(l.acc.iter().enumerate().map(|(i, &c)| (c, format!("acc {}", XYZ[i]))));
    roles.extend(l.gyro.iter().flat_map(|g| g.iter().enumerate().map(|(i, &c)| (c, format!("gyro {}", XYZ[i])))));
    roles.extend(l.temp.iter().map(|&c| (c, "temperature".to_string())));
    roles
        .extend(l.mag.iter().flat_map(|g| g.iter().enumerate().map(|(i, &c)| (c, format!("magnetometer {}", XYZ[i])))));
    for (c, _) in &roles {
        if *c >= n_fields {
            return Err(format!("column {c} (0-based) does not exist: the first row has {n_fields} fields"));
        }
    }
    for (i, (c, role)) in roles.iter().enumerate() {
        if let Some((_, other)) = roles[..i].iter().find(|(o, _)| o == c) {
            return Err(format!(
                "column {c} is chosen twice, as {other} and as {role}: each column can have one role (check --acc-cols, --gyro-cols, --mag-cols, --time-col)"
            ));
        }
    }
    Ok(l)
}
