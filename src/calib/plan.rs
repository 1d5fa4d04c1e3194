//! Target orientations and pose coverage.
//!
//! A target is a unit vector in the sensor frame: the direction the accelerometer
//! reading should point to in that pose. A resting accelerometer measures specific
//! force, which points *up* (opposite to gravity), so a target of `+z` means "z axis up".
//!
//! The 30 default targets are the vertices of an icosidodecahedron: the 6 axis
//! directions (±x, ±y, ±z) and 24 directions `(±1/2, ±φ/2, ±φ²/2)/φ` with cyclic
//! permutations (φ the golden ratio). Neighbouring targets are 36° apart. For any
//! other count a Fibonacci spiral spreads the targets evenly.

/// Unit vector helper.
pub fn normalize(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n > 0.0 { [v[0] / n, v[1] / n, v[2] / n] } else { [0.0, 0.0, 1.0] }
}

/// Angle between two vectors in degrees (0…180).
pub fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (a, b) = (normalize(a), normalize(b));
    let dot = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
    dot.acos().to_degrees()
}

/// The 30 vertices of an icosidodecahedron as unit vectors; the first six are ±x, ±y, ±z.
pub fn icosidodecahedron() -> Vec<[f64; 3]> {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v =
        vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    let (a, b, c) = (0.5, phi / 2.0, phi * phi / 2.0);
    for sa in [1.0, -1.0] {
        for sb in [1.0, -1.0] {
            for sc in [1.0, -1.0] {
                let p = [sa * a, sb * b, sc * c];
                for shift in 0..3 {
                    v.push(normalize([p[shift % 3], p[(shift + 1) % 3], p[(shift + 2) % 3]]));
                }
            }
        }
    }
    v
}

/// `n` target directions spread over the sphere: the icosidodecahedron for 30, a
/// Fibonacci spiral otherwise.
pub fn targets(n: usize) -> Vec<[f64; 3]> {
    if n == 30 {
        return icosidodecahedron();
    }
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let theta = golden * i as f64;
            [r * theta.cos(), r * theta.sin(), z]
        })
        .collect()
}

/// For each target, the index of the nearest of `directions` within `tolerance_deg`, if any.
pub fn coverage(targets: &[[f64; 3]], directions: &[[f64; 3]], tolerance_deg: f64) -> Vec<Option<usize>> {
    targets
        .iter()
        .map(|t| {
            directions
                .iter()
                .enumerate()
                .map(|(i, d)| (i, angle_deg(*t, *d)))
                .filter(|(_, a)| *a <= tolerance_deg)
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .map(|(i, _)| i)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosidodecahedron_is_thirty_evenly_spread_unit_vectors() {
        let v = icosidodecahedron();
        assert_eq!(v.len(), 30);
        for (i, a) in v.iter().enumerate() {
            assert!((a.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
            let nearest =
                v.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, b)| angle_deg(*a, *b)).fold(180.0, f64::min);
            assert!((nearest - 36.0).abs() < 1e-9, "nearest neighbour {nearest}°");
        }
    }

    #[test]
    fn fibonacci_targets_have_no_close_pairs() {
        let v = targets(12);
        assert_eq!(v.len(), 12);
        for (i, a) in v.iter().enumerate() {
            for b in v.iter().skip(i + 1) {
                assert!(angle_deg(*a, *b) > 30.0);
            }
        }
    }

    #[test]
    fn coverage_finds_nearest_within_tolerance() {
        let t = vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
        let d = vec![[0.05, 0.0, 1.0], [0.0, 1.0, 0.0]];
        assert_eq!(coverage(&t, &d, 10.0), vec![Some(0), None]);
    }
}
