//! Known orientations: the pose list of a robot's program or a fixture's faces, and how
//! the captured poses are matched to it.
//!
//! Each listed pose is the **up** direction in the fixture's frame: the way the specific
//! force points at rest (away from the Earth), as a unit vector. A list is a CSV of one row
//! per pose — `ux,uy,uz`, or `roll,pitch` in degrees with
//! u = (−sin θ, sin φ cos θ, cos φ cos θ) (roll φ about x, then pitch θ about y; 0, 0 is
//! z up) — or a built-in set:
//!
//! - `6`: +x, −x, +y, −y, +z, −z up (the six-position test), in that order;
//! - `12`: the cube's twelve edges up, (±1, ±1, 0)/√2, (±1, 0, ±1)/√2, (0, ±1, ±1)/√2, signs
//!   + before −, in that order;
//! - `18`: the six faces, then the twelve edges;
//! - `24`: each face up at four headings (0°, 90°, 180°, 270° about the vertical), faces in
//!   the order of `6` — the heading does not change the up direction, so each up appears
//!   four times;
//! - `robot30`: 30 directions spread evenly over the sphere (the icosidodecahedron's
//!   vertices, as the wizard's targets), as a robot's program would spread them.

use std::path::Path;

use super::plan::{angle_deg, icosidodecahedron, normalize};

/// A list of known orientations.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseList {
    /// The built-in set's name or the file's name.
    pub name: String,
    /// Each pose's up direction in the fixture's frame (unit).
    pub ups: Vec<[f64; 3]>,
    /// Each pose in words: "+x up", "roll 45°, pitch 0°", "(0.707, 0, 0.707)".
    pub labels: Vec<String>,
}

/// The names of the built-in sets.
pub const BUILT_IN: [&str; 5] = ["6", "12", "18", "24", "robot30"];

/// The up direction of roll φ and pitch θ (degrees): (−sin θ, sin φ cos θ, cos φ cos θ).
pub fn up_from_roll_pitch(roll_deg: f64, pitch_deg: f64) -> [f64; 3] {
    let (r, p) = (roll_deg.to_radians(), pitch_deg.to_radians());
    [-p.sin(), r.sin() * p.cos(), r.cos() * p.cos()]
}

fn faces() -> Vec<([f64; 3], String)> {
    let names = ["+x", "−x", "+y", "−y", "+z", "−z"];
    let dirs =
        [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    dirs.iter().zip(names).map(|(d, n)| (*d, format!("{n} up"))).collect()
}

fn edges() -> Vec<([f64; 3], String)> {
    let mut out = Vec::new();
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        for sa in [1.0, -1.0] {
            for sb in [1.0, -1.0] {
                let mut d = [0.0; 3];
                d[a] = sa;
                d[b] = sb;
                let axis = |i: usize, s: f64| format!("{}{}", if s > 0.0 { "+" } else { "−" }, ["x", "y", "z"][i]);
                out.push((normalize(d), format!("edge {}{} up", axis(a, sa), axis(b, sb))));
            }
        }
    }
    out
}

impl PoseList {
    /// A built-in set by name (see the module's docs).
    pub fn built_in(name: &str) -> Option<Self> {
        let entries: Vec<([f64; 3], String)> = match name {
            "6" => faces(),
            "12" => edges(),
            "18" => faces().into_iter().chain(edges()).collect(),
            "24" => faces()
                .into_iter()
                .flat_map(|(d, n)| [0, 90, 180, 270].map(|h| (d, format!("{n}, heading {h}°"))))
                .collect(),
            "robot30" => icosidodecahedron()
                .into_iter()
                .map(|d| (d, format!("({:.3}, {:.3}, {:.3})", d[0], d[1], d[2])))
                .collect(),
            _ => return None,
        };
        let (ups, labels) = entries.into_iter().unzip();
        Some(Self { name: name.into(), ups, labels })
    }

    /// A built-in set's name, or a CSV file of `ux,uy,uz` or `roll,pitch` (degrees) rows.
    pub fn read(spec: &str) -> Result<Self, String> {
        if let Some(l) = Self::built_in(spec) {
            return Ok(l);
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(format!("--orientations {spec}: neither a built-in set ({}) nor a file", BUILT_IN.join(", ")));
        }
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// A pose list's CSV text (`name` in its messages).
    pub fn parse(text: &str, name: &str) -> Result<Self, String> {
        let mut lines =
            text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((hl, header)) = lines.next() else { return Err(format!("{name}: no pose in the list")) };
        let cols: Vec<String> = header.split([',', ';', '\t']).map(|c| c.trim().to_ascii_lowercase()).collect();
        let find = |n: &str| cols.iter().position(|c| c == n);
        enum Kind {
            Up([usize; 3]),
            RollPitch(usize, usize),
        }
        let kind = match (find("ux"), find("uy"), find("uz"), find("roll"), find("pitch")) {
            (Some(x), Some(y), Some(z), _, _) => Kind::Up([x, y, z]),
            (_, _, _, Some(r), Some(p)) => Kind::RollPitch(r, p),
            _ => {
                return Err(format!(
                    "{name}:{}: the header names neither ux,uy,uz nor roll,pitch (found '{}')",
                    hl + 1,
                    header.trim()
                ));
            }
        };
        let (mut ups, mut labels) = (Vec::new(), Vec::new());
        for (i, line) in lines {
            let fields: Vec<&str> = line.split([',', ';', '\t']).map(str::trim).collect();
            let num = |c: usize| -> Result<f64, String> {
                let f = fields.get(c).ok_or_else(|| format!("{name}:{}: column {} is missing", i + 1, c + 1))?;
                f.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("{name}:{}:{}: '{f}' is not a number", i + 1, c + 1))
            };
            match kind {
                Kind::Up(c) => {
                    let v = [num(c[0])?, num(c[1])?, num(c[2])?];
                    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    if n < 1e-9 {
                        return Err(format!("{name}:{}: the up direction (0, 0, 0) has no direction", i + 1));
                    }
                    ups.push(normalize(v));
                    labels.push(format!("({}, {}, {})", fields[c[0]], fields[c[1]], fields[c[2]]));
                }
                Kind::RollPitch(r, p) => {
                    let (roll, pitch) = (num(r)?, num(p)?);
                    ups.push(up_from_roll_pitch(roll, pitch));
                    labels.push(format!("roll {roll}°, pitch {pitch}°"));
                }
            }
        }
        if ups.is_empty() {
            return Err(format!("{name}: no pose in the list"));
        }
        let file = Path::new(name).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| name.into());
        Ok(Self { name: file, ups, labels })
    }

    pub fn len(&self) -> usize {
        self.ups.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ups.is_empty()
    }

    /// Whether this is the six-position set (±x, ±y, ±z, each once).
    pub fn six_position_axes(&self) -> Option<[[usize; 2]; 3]> {
        if self.len() != 6 {
            return None;
        }
        let find = |d: [f64; 3]| self.ups.iter().position(|u| angle_deg(*u, d) < 1.0);
        let mut out = [[0; 2]; 3];
        for (axis, slot) in out.iter_mut().enumerate() {
            let mut plus = [0.0; 3];
            plus[axis] = 1.0;
            let minus = plus.map(|v: f64| -v);
            *slot = [find(plus)?, find(minus)?];
        }
        Some(out)
    }
}

/// How captured poses are matched to a list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Match {
    /// In capture order: pose k is the list's pose k (a robot's program).
    #[default]
    Order,
    /// Each pose to the list's nearest direction (a cube turned by hand), through the
    /// directions of a first calibration with the fixture's frame taken as the sensor's.
    Nearest,
}

/// The list's pose (index) of each captured pose; `directions` are the poses' calibrated
/// up directions in the sensor frame (for `Nearest`). With `Order`, `n_poses` must be the
/// list's length, or one more when the recording's first still interval (on the table,
/// before the program) is not a list pose — then the first pose maps to `None`.
pub fn match_poses(list: &PoseList, directions: &[[f64; 3]], how: Match) -> Result<Vec<Option<usize>>, String> {
    let n = directions.len();
    match how {
        Match::Order => {
            if n == list.len() {
                Ok((0..n).map(Some).collect())
            } else if n == list.len() + 1 {
                Ok(std::iter::once(None).chain((0..list.len()).map(Some)).collect())
            } else {
                Err(format!(
                    "{n} poses were found, the list {} has {}: matched in order, they must be as many (or one more, a still start on the table)",
                    list.name,
                    list.len()
                ))
            }
        }
        Match::Nearest => {
            // Distinct directions of the list (a heading repeats an up direction).
            let mut used = vec![0usize; list.len()];
            let mut out = Vec::with_capacity(n);
            for (k, d) in directions.iter().enumerate() {
                let mut by_angle: Vec<(usize, f64)> = list.ups.iter().map(|u| angle_deg(*u, *d)).enumerate().collect();
                by_angle.sort_by(|a, b| a.1.total_cmp(&b.1));
                let (best, a1) = by_angle[0];
                // The nearest direction that is not the same up as the best.
                let second = by_angle.iter().find(|(i, _)| angle_deg(list.ups[*i], list.ups[best]) > 1.0);
                if a1 > 25.0 {
                    return Err(format!(
                        "pose {} is {a1:.0}° from the nearest pose of {} (its pose {}): the list does not fit these poses",
                        k + 1,
                        list.name,
                        best + 1
                    ));
                }
                if let Some(&(other, a2)) = second
                    && a1 > 0.5 * a2
                {
                    return Err(format!(
                        "pose {} lies between the list's poses {} and {} ({a1:.0}° and {a2:.0}°): the match is ambiguous; match them in order (--match order)",
                        k + 1,
                        best + 1,
                        other + 1
                    ));
                }
                // Among the list's poses with this up direction, the first not yet used.
                let same: Vec<usize> =
                    (0..list.len()).filter(|i| angle_deg(list.ups[*i], list.ups[best]) <= 1.0).collect();
                let pick = same.iter().copied().find(|i| used[*i] == 0).unwrap_or(best);
                used[pick] += 1;
                out.push(Some(pick));
            }
            // The recording's still start (on the table, before the list) repeats a pose of
            // the list: it is not a list pose.
            if let Some(Some(first)) = out.first().copied()
                && used[first] > 1
            {
                used[first] -= 1;
                out[0] = None;
            }
            if let Some((i, _)) = used.iter().enumerate().find(|(_, c)| **c > 1) {
                let poses: Vec<String> =
                    out.iter().enumerate().filter(|(_, m)| **m == Some(i)).map(|(k, _)| (k + 1).to_string()).collect();
                let more = if n > list.len() {
                    format!(
                        " ({n} still intervals were found for a list of {}: a longer --min-still leaves out the short ones, or the list can name every pose)",
                        list.len()
                    )
                } else {
                    String::new()
                };
                return Err(format!(
                    "poses {} all match the list's pose {} ({}): the match is ambiguous{more}",
                    poses.join(", "),
                    i + 1,
                    list.labels[i]
                ));
            }
            Ok(out)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_sets_have_their_directions_and_order() {
        let six = PoseList::built_in("6").unwrap();
        assert_eq!(six.ups[0], [1.0, 0.0, 0.0]);
        assert_eq!(six.ups[5], [0.0, 0.0, -1.0]);
        assert_eq!(six.six_position_axes(), Some([[0, 1], [2, 3], [4, 5]]));
        let twelve = PoseList::built_in("12").unwrap();
        assert_eq!(twelve.len(), 12);
        assert!(twelve.ups.iter().all(|u| (u.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12));
        assert_eq!(PoseList::built_in("18").unwrap().len(), 18);
        let cube = PoseList::built_in("24").unwrap();
        assert_eq!(cube.len(), 24);
        assert_eq!(cube.ups[3], [1.0, 0.0, 0.0]);
        assert_eq!(PoseList::built_in("robot30").unwrap().len(), 30);
        assert!(PoseList::built_in("7").is_none());
    }

    #[test]
    fn roll_and_pitch_give_the_up_direction() {
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(up_from_roll_pitch(0.0, 0.0), [0.0, 0.0, 1.0]));
        assert!(close(up_from_roll_pitch(90.0, 0.0), [0.0, 1.0, 0.0]));
        assert!(close(up_from_roll_pitch(0.0, 90.0), [-1.0, 0.0, 0.0]));
        let l = PoseList::parse("roll,pitch\n0,0\n45,0\n", "poses.csv").unwrap();
        assert_eq!(l.labels[1], "roll 45°, pitch 0°");
        let e = PoseList::parse("ux,uy,uz\n1,0,0\n0,0,zero\n", "/x/poses.csv").unwrap_err();
        assert!(e.contains("poses.csv:3:3: 'zero' is not a number"), "{e}");
        assert!(PoseList::parse("a,b\n1,2\n", "p.csv").unwrap_err().contains("neither ux,uy,uz nor roll,pitch"));
        assert!(PoseList::parse("ux,uy,uz\n0,0,0\n", "p.csv").unwrap_err().contains("no direction"));
    }

    #[test]
    fn poses_match_in_order_or_by_nearest_direction() {
        let six = PoseList::built_in("6").unwrap();
        let dirs: Vec<[f64; 3]> = [4usize, 0, 2, 5, 1, 3].iter().map(|&i| six.ups[i]).collect();
        assert_eq!(match_poses(&six, &dirs, Match::Order).unwrap(), (0..6).map(Some).collect::<Vec<_>>());
        let nearest = match_poses(&six, &dirs, Match::Nearest).unwrap();
        assert_eq!(nearest, [4, 0, 2, 5, 1, 3].map(Some));
        // A still start before the program.
        let mut seven = vec![[0.0, 0.0, 1.0]];
        seven.extend(&dirs);
        assert_eq!(match_poses(&six, &seven, Match::Order).unwrap()[0], None);
        assert!(match_poses(&six, &dirs[..5], Match::Order).unwrap_err().contains("5 poses were found"));
        // Two poses on one face, or one between two faces: refused.
        let twice = vec![six.ups[5], six.ups[0], six.ups[0], six.ups[2], six.ups[3], six.ups[4]];
        assert!(match_poses(&six, &twice, Match::Nearest).unwrap_err().contains("poses 2, 3 all match"));
        let between = vec![[22f64.to_radians().cos(), 22f64.to_radians().sin(), 0.0]];
        let eighteen = PoseList::built_in("18").unwrap();
        assert!(
            match_poses(&eighteen, &between, Match::Nearest).unwrap_err().contains("between the list's poses 1 and 7")
        );
        let off = vec![normalize([1.0, 1.0, 0.05])];
        assert!(match_poses(&six, &off, Match::Nearest).unwrap_err().contains("does not fit"));
        // By nearest direction too, a still start that repeats a listed pose is not one.
        let mut again = vec![six.ups[4]];
        again.extend(&dirs);
        assert_eq!(match_poses(&six, &again, Match::Nearest).unwrap()[..2], [None, Some(4)]);
        // The 24-position set: each up four times, filled in turn.
        let cube = PoseList::built_in("24").unwrap();
        let m = match_poses(&cube, &[six.ups[0], six.ups[0]], Match::Nearest).unwrap();
        assert_eq!(m, [Some(0), Some(1)]);
    }
}
