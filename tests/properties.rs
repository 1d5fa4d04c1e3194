//! Properties of the models at random parameters (proptest): each triad's calibration undoes
//! its sensor model, the accelerometer's analytic Jacobian matches central differences, and
//! the autopilots' own application formulas reproduce S (m_raw − b) from the exported
//! parameters for any magnetometer calibration.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use plumb::calib::gyro::GyroParams;
use plumb::calib::mag::MagParams;
use plumb::calib::model::Params;
use plumb::io::export_mag::{ardupilot, ardupilot_apply, parse_params, px4, px4_apply};
use proptest::prelude::*;

mod common;

fn vec3(r: f64) -> impl Strategy<Value = [f64; 3]> {
    [-r..r, -r..r, -r..r]
}

/// Accelerometer parameters: scales within 10 %, misalignments within 20 mrad, biases 0.5 m/s².
fn acc_params() -> impl Strategy<Value = Params> {
    ([0.9..1.1f64, 0.9..1.1, 0.9..1.1], vec3(0.02), vec3(0.5))
        .prop_map(|(k, a, b)| Params::from_array([k[0], k[1], k[2], a[0], a[1], a[2], b[0], b[1], b[2]]))
}

/// Magnetometer parameters: S symmetric positive definite near the identity, R within 3°, b 40 µT.
fn mag_params() -> impl Strategy<Value = MagParams> {
    ([0.8..1.2f64, 0.8..1.2, 0.8..1.2], vec3(0.08), vec3(0.05), vec3(40.0)).prop_map(|(d, o, r, b)| {
        MagParams::from_array([d[0], d[1], d[2], o[0], o[1], o[2], r[0], r[1], r[2], b[0], b[1], b[2]])
    })
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol * (1.0 + b[i].abs()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn the_accelerometers_calibration_undoes_its_sensor(p in acc_params(), f in vec3(20.0)) {
        prop_assert!(close(p.apply(p.distort(f)), f, 1e-12), "{:?}", p);
    }

    #[test]
    fn the_gyroscopes_calibration_undoes_its_sensor(
        k in [0.9..1.1f64, 0.9..1.1, 0.9..1.1],
        a in [-0.02..0.02f64, -0.02..0.02, -0.02..0.02, -0.02..0.02, -0.02..0.02, -0.02..0.02],
        b in vec3(0.05),
        w in vec3(5.0),
    ) {
        let g = GyroParams::from_array([k[0], k[1], k[2], a[0], a[1], a[2], a[3], a[4], a[5], b[0], b[1], b[2]]);
        prop_assert!(close(g.apply(g.distort(w)), w, 1e-12), "{:?}", g);
    }

    #[test]
    fn the_magnetometers_calibration_undoes_its_sensor(m in mag_params(), dir in vec3(1.0)) {
        // The sensor's reading of a field m_body: raw = S⁻¹ Rᵀ m_body + b.
        let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        prop_assume!(n > 0.1);
        let body = nalgebra::Vector3::new(dir[0], dir[1], dir[2]) * (48.0 / n);
        let raw = m.s_matrix().try_inverse().unwrap() * m.r_matrix().transpose() * body + m.offset();
        let got = m.apply([raw.x, raw.y, raw.z]);
        prop_assert!(close(got, [body.x, body.y, body.z], 1e-10), "{:?} → {:?}", m, got);
    }

    #[test]
    fn the_accelerometers_jacobian_matches_central_differences(p in acc_params(), raw in vec3(12.0)) {
        let (_, j) = p.apply_with_jacobian(raw);
        let x = p.to_array();
        for k in 0..9 {
            let h = 1e-6 * (1.0 + x[k].abs());
            let (mut up, mut down) = (x, x);
            up[k] += h;
            down[k] -= h;
            let (fu, fd) = (Params::from_array(up).apply(raw), Params::from_array(down).apply(raw));
            for a in 0..3 {
                let numeric = (fu[a] - fd[a]) / (2.0 * h);
                prop_assert!((j[k][a] - numeric).abs() <= 1e-6 * (1.0 + numeric.abs()), "∂f{a}/∂x{k}: {} vs {numeric}", j[k][a]);
            }
        }
    }

    #[test]
    fn the_autopilots_formulas_give_s_raw_minus_b(m in mag_params(), raw in vec3(0.8)) {
        // A section in Gauss with these parameters (R is dropped by both exports).
        let mut section = px4_section();
        section.params = m;
        section.params.bx /= 100.0;
        section.params.by /= 100.0;
        section.params.bz /= 100.0;
        let want = section.params.soft(raw);
        let (text, _) = px4(&section, 0).unwrap();
        let got = px4_apply(&parse_params(&text), 0, raw);
        prop_assert!(close(got, want, 1e-6), "PX4 {got:?} vs {want:?}\n{text}");
        let (text, _) = ardupilot(&section, 1).unwrap();
        let got = ardupilot_apply(&parse_params(&text), 1, raw.map(|v| v * 1000.0)).map(|v| v / 1000.0);
        prop_assert!(close(got, want, 1e-6), "ArduPilot {got:?} vs {want:?}\n{text}");
    }
}

/// A magnetometer section in Gauss (PX4's own test recording calibrated), whose parameters
/// each case replaces.
fn px4_section() -> plumb::io::result_mag::Magnetometer {
    use std::sync::OnceLock;
    static SECTION: OnceLock<plumb::io::result_mag::Magnetometer> = OnceLock::new();
    SECTION
        .get_or_init(|| {
            let points = common::px4_mag_points();
            let options =
                plumb::calib::mag::MagOptions { units: Some(plumb::calib::mag::MagUnits::Gauss), ..Default::default() };
            let c = plumb::calib::mag::calibrate(&points, &[], &options).unwrap();
            plumb::io::result_mag::Magnetometer::from_calibration(&c)
        })
        .clone()
}
