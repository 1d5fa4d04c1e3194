//! Column roles from header names: which column is time (and in which unit), which are
//! the accelerometer's, the gyroscope's, a temperature or a counter.

use super::*;

/// What a header name means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Role {
    /// A time column and its factor to seconds, when the name states it.
    Time(Option<f64>),
    Acc(usize),
    Gyro(usize),
    /// A magnetometer axis: never taken for the accelerometer or the gyroscope.
    Mag(usize),
    Axis(usize),
    Temp,
    Counter,
    Other,
}

impl Role {
    /// In words, for the reading.
    pub(super) fn describe(self) -> String {
        const XYZ: [&str; 3] = ["x", "y", "z"];
        match self {
            Role::Time(_) => "time".into(),
            Role::Acc(a) => format!("acc {}", XYZ[a]),
            Role::Gyro(a) => format!("gyro {}", XYZ[a]),
            Role::Mag(a) => format!("magnetometer {}", XYZ[a]),
            Role::Axis(a) => format!("axis {}", XYZ[a]),
            Role::Temp => "temperature".into(),
            Role::Counter => "counter".into(),
            Role::Other => "ignored".into(),
        }
    }
}

pub(super) fn normalise(name: &[u8]) -> String {
    name.iter().filter(|b| b.is_ascii_alphanumeric()).map(|b| b.to_ascii_lowercase() as char).collect()
}

/// A header name taken apart: its words (lower case, letters and digits only), the unit it
/// states (in brackets, `[ns]`, `(deg/s)`, or as a last word, `_us`, `_mps2`), and an axis
/// given as an index (`gyro_rad[0]`).
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct NameParts {
    pub(super) words: String,
    pub(super) unit: Option<String>,
}

/// Unit words a name may end in (after its quantity): time, acceleration, rate of turn, field.
const UNIT_WORDS: [&str; 24] = [
    "s", "sec", "ms", "msec", "us", "usec", "ns", "nsec", "mps2", "ms2", "mss", "g", "dps", "degs", "degps", "rads",
    "radps", "rad", "deg", "ut", "nt", "gauss", "counts", "lsb",
];

pub(super) fn name_parts(raw: &[u8]) -> NameParts {
    let text = String::from_utf8_lossy(raw);
    let mut s = text.trim().trim_matches('"').trim_matches('\'').trim();
    if s == "%time" {
        // `rostopic echo -p`: the receive time, in nanoseconds.
        return NameParts { words: "time".into(), unit: Some("ns".into()) };
    }
    s = s.trim_start_matches(['#', '%']).trim();
    let mut unit = None;
    let mut axis = None;
    // Brackets at the end: an axis index `[0]` or a unit `[m s^-2]`, `(deg/s)`.
    for _ in 0..2 {
        let Some(close) = s.chars().last().filter(|c| *c == ']' || *c == ')') else { break };
        let open = if close == ']' { '[' } else { '(' };
        let Some(at) = s.rfind(open) else { break };
        let inside = s[at + 1..s.len() - 1].trim();
        match inside {
            "0" | "1" | "2" if axis.is_none() => axis = inside.chars().next(),
            _ if unit.is_none() && !inside.is_empty() => unit = Some(inside.to_string()),
            _ => break,
        }
        s = s[..at].trim_end();
    }
    let mut words: Vec<String> = s
        .split(['_', '.', ' ', '-', ':', '/'])
        .map(|w| w.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect::<String>())
        .filter(|w| !w.is_empty())
        .collect();
    // `rostopic echo -p` prefixes every field with `field.`.
    if words.len() > 1 && words[0] == "field" {
        words.remove(0);
    }
    // EuRoC / TUM-VI / Kalibr name the frames: `w_RS_S_x` (of R in S, in S).
    if let Some(i) = words.windows(2).position(|w| w[0] == "rs" && w[1] == "s") {
        words.drain(i..i + 2);
    }
    if unit.is_none() && words.len() >= 2 {
        for k in (1..=3.min(words.len() - 1)).rev() {
            let tail: String = words[words.len() - k..].concat();
            if UNIT_WORDS.contains(&tail.as_str()) {
                unit = Some(tail);
                words.truncate(words.len() - k);
                break;
            }
        }
    }
    let mut joined: String = words.concat();
    if let Some(a) = axis {
        joined.push(match a {
            '0' => 'x',
            '1' => 'y',
            _ => 'z',
        });
    }
    NameParts { words: joined, unit }
}

/// The factor to seconds of a time unit as written (`ns`, `µs`, `msec`, `seconds`…).
pub(super) fn time_unit_factor(unit: &str) -> Option<f64> {
    match unit.trim().to_lowercase().replace(' ', "").as_str() {
        "s" | "sec" | "secs" | "second" | "seconds" => Some(1.0),
        "ms" | "msec" | "millis" | "millisecond" | "milliseconds" => Some(1e-3),
        "us" | "µs" | "μs" | "usec" | "microsecond" | "microseconds" => Some(1e-6),
        "ns" | "nsec" | "nanosecond" | "nanoseconds" => Some(1e-9),
        _ => None,
    }
}

pub(super) fn role_of(name: &[u8]) -> Role {
    let parts = name_parts(name);
    let n = parts.words;
    let stated = parts.unit.as_deref().and_then(time_unit_factor);
    let time_scale = |rest: &str| match rest {
        "" => Some(stated),
        "s" | "sec" | "secs" | "seconds" => Some(Some(1.0)),
        "ms" | "msec" => Some(Some(1e-3)),
        "us" | "usec" => Some(Some(1e-6)),
        "ns" | "nsec" => Some(Some(1e-9)),
        _ => None,
    };
    if n == "sampletimefine" {
        // Xsens: 10 kHz ticks, wrapping at 2³².
        return Role::Time(Some(1e-4));
    }
    if matches!(n.as_str(), "headerstamp" | "stamp") {
        // ROS header stamps as `rostopic echo -p` prints them: nanoseconds.
        return Role::Time(stated.or(Some(1e-9)));
    }
    for prefix in ["timestamp", "time", "t"] {
        if let Some(rest) = n.strip_prefix(prefix)
            && let Some(scale) = time_scale(rest)
        {
            return Role::Time(scale);
        }
    }
    if matches!(n.as_str(), "sec" | "secs" | "seconds" | "secondselapsed" | "elapsed" | "sampletimecoarse") {
        return Role::Time(Some(1.0));
    }
    if matches!(n.as_str(), "temp" | "temperature" | "tempc" | "temperaturec" | "degc" | "imutemp" | "tc") {
        return Role::Temp;
    }
    if matches!(
        n.as_str(),
        "n" | "i"
            | "idx"
            | "index"
            | "nsamples"
            | "sample"
            | "samples"
            | "count"
            | "counter"
            | "packetcounter"
            | "seq"
            | "headerseq"
    ) {
        return Role::Counter;
    }
    let axis_of = |c: char| match c {
        'x' => Some(0),
        'y' => Some(1),
        'z' => Some(2),
        _ => None,
    };
    if n.len() == 1 {
        if let Some(a) = n.chars().next().and_then(axis_of) {
            return Role::Axis(a);
        }
        return Role::Other;
    }
    const ACC: [&str; 9] =
        ["a", "acc", "accl", "accel", "acceleration", "accelerometer", "linearacceleration", "imuacc", "alpha"];
    const GYRO: [&str; 12] = [
        "g",
        "gyr",
        "gyro",
        "gyroscope",
        "w",
        "omega",
        "rot",
        "rate",
        "angularvelocity",
        "angvel",
        "rateofturn",
        "imugyro",
    ];
    const MAG: [&str; 9] = ["m", "mag", "magn", "magnetometer", "magneticfield", "compass", "imumag", "field", "h"];
    if let Some(last) = n.chars().last()
        && let Some(axis) = axis_of(last)
    {
        let stem = &n[..n.len() - 1];
        if ACC.contains(&stem) {
            return Role::Acc(axis);
        }
        if GYRO.contains(&stem) {
            return Role::Gyro(axis);
        }
        if MAG.contains(&stem) {
            return Role::Mag(axis);
        }
    }
    if let Some(first) = n.chars().next()
        && let Some(axis) = axis_of(first)
    {
        if ["acc", "accel", "a"].contains(&&n[1..]) {
            return Role::Acc(axis);
        }
        if ["gyro", "gyr", "g"].contains(&&n[1..]) {
            return Role::Gyro(axis);
        }
        if ["mag", "m"].contains(&&n[1..]) {
            return Role::Mag(axis);
        }
    }
    Role::Other
}

/// Column layout of the data rows (0-based columns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// Time column and the factor to seconds.
    pub time: Option<(usize, f64)>,
    pub acc: [usize; 3],
    pub gyro: Option<[usize; 3]>,
    pub temp: Option<usize>,
    /// The magnetometer's x, y, z columns.
    pub mag: Option<[usize; 3]>,
}

impl Layout {
    /// Acceleration columns only, with an optional time column.
    pub fn acc_only(time: Option<(usize, f64)>, acc: [usize; 3]) -> Self {
        Self { time, acc, gyro: None, temp: None, mag: None }
    }

    /// (column, slot) of every channel, sorted by column; slots are
    /// 0 time, 1–3 acc, 4–6 gyro, 7 temperature, 8–10 magnetometer.
    pub(super) fn wanted(&self) -> Vec<(usize, usize)> {
        let mut w: Vec<(usize, usize)> = Vec::with_capacity(N_SLOTS);
        if let Some((t, _)) = self.time {
            w.push((t, 0));
        }
        w.extend(self.acc.iter().enumerate().map(|(i, &c)| (c, 1 + i)));
        if let Some(g) = self.gyro {
            w.extend(g.iter().enumerate().map(|(i, &c)| (c, 4 + i)));
        }
        if let Some(t) = self.temp {
            w.push((t, 7));
        }
        if let Some(m) = self.mag {
            w.extend(m.iter().enumerate().map(|(i, &c)| (c, 8 + i)));
        }
        w.sort_unstable();
        w
    }
}

/// A header's roles, as far as they go.
pub(super) struct HeaderRoles {
    pub(super) roles: Vec<Role>,
    /// The time column is Xsens' SampleTimeFine (it wraps at 2³² ticks).
    pub(super) stf: bool,
    /// Names that only an Xsens MT Manager export has.
    pub(super) xsens: bool,
    /// The time column and its factor to seconds, when the header states it.
    pub(super) time: Option<(usize, Option<f64>)>,
    /// The unit each column's name states.
    pub(super) units: Vec<Option<String>>,
    pub(super) acc: Option<[usize; 3]>,
    pub(super) gyro: Option<[usize; 3]>,
    pub(super) temp: Option<usize>,
    pub(super) mag: Option<[usize; 3]>,
}

pub(super) fn header_roles(fields: &[&[u8]]) -> HeaderRoles {
    let roles: Vec<Role> = fields.iter().map(|f| role_of(f)).collect();
    let units: Vec<Option<String>> = fields.iter().map(|f| name_parts(f).unit).collect();
    let mut acc = [None; 3];
    let mut gyro = [None; 3];
    let mut mag = [None; 3];
    let mut axis = [None; 3];
    let mut time = None;
    let mut temp = None;
    for (i, r) in roles.iter().enumerate() {
        match *r {
            Role::Time(s) if time.is_none() => time = Some((i, s)),
            Role::Acc(a) if acc[a].is_none() => acc[a] = Some(i),
            Role::Gyro(a) if gyro[a].is_none() => gyro[a] = Some(i),
            Role::Mag(a) if mag[a].is_none() => mag[a] = Some(i),
            Role::Axis(a) if axis[a].is_none() => axis[a] = Some(i),
            Role::Temp if temp.is_none() => temp = Some(i),
            _ => {}
        }
    }
    let pick = |v: [Option<usize>; 3]| -> Option<[usize; 3]> { Some([v[0]?, v[1]?, v[2]?]) };
    let stf = time.is_some_and(|(i, _)| name_parts(fields[i]).words == "sampletimefine");
    let xsens = fields.iter().any(|f| matches!(normalise(f).as_str(), "sampletimefine" | "packetcounter"));
    HeaderRoles {
        acc: pick(acc).or_else(|| pick(axis)),
        gyro: pick(gyro),
        mag: pick(mag),
        time,
        temp,
        roles,
        units,
        stf,
        xsens,
    }
}

/// The layout a header names, when it names the three acceleration columns.
/// A time column whose name states no unit gets the factor 1 here; whether it stated one
/// is [`header_states_time_unit`] (the live line protocol then tells the unit from the steps).
pub fn layout_from_header(fields: &[&[u8]]) -> Option<Layout> {
    let h = header_roles(fields);
    Some(Layout {
        time: h.time.map(|(c, f)| (c, f.unwrap_or(1.0))),
        acc: h.acc?,
        gyro: h.gyro,
        temp: h.temp,
        mag: h.mag,
    })
}

/// Whether a header's time column states its unit (`t_ms`, `timestamp [ns]`).
pub fn header_states_time_unit(fields: &[&[u8]]) -> bool {
    header_roles(fields).time.is_some_and(|(_, f)| f.is_some())
}

pub(super) fn metadata_rate(fields: &[&[u8]]) -> Option<f64> {
    let [key, value] = fields else { return None };
    let k = normalise(key);
    let is_rate = ["fs", "rate", "samplerate", "samplingrate", "samplingfrequency", "frequency", "hz", "odr", "ratehz"]
        .contains(&k.as_str());
    let v = parse_number(value).ok()?;
    (is_rate && v > 0.0).then_some(v)
}
