//! The magnetometer in the wizard, driven headless on virtual time: a simulated 9-axis
//! session calibrates its magnetometer with the other two triads (a refit gives the same
//! numbers), and the Magnetometer screen refits on the worker as the hand turns until every
//! gate passes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use egui_kittest::kittest::Queryable;
use plumb::calib::mag::MAG_PARAM_NAMES;
use plumb::ui::app::{FitState, Step};

#[test]
fn a_simulated_session_calibrates_its_magnetometer_with_the_poses_and_a_refit_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = settings(dir.path());
    s.field.mode = plumb::ui::app::FieldMode::Value;
    s.field.value_ut = 48.0;
    let mut h = harness(app(s, vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 3000, |a| a.poses.len() == 30), "captured only {} poses", h.state().poses.len());
    assert!(step_until(&mut h, 3000, |a| a.step == Step::Results && a.fit_state == FitState::Done));
    assert!(step_until(&mut h, 500, |a| a.saves_in_flight == 0));
    let app = h.state();
    let m = app.result.as_ref().unwrap().magnetometer.clone().expect("the simulated IMU has a magnetometer");
    let truth = plumb::calib::simulate::random_mag_truth(app.settings.sim_seed).to_array();
    let (p, sg) = (m.params.to_array(), m.sigma.to_array());
    // The alignment (estimated from the poses) and the hard iron to 4σ, the hard iron also
    // within 1 µT.
    assert!(m.aligned);
    for i in 6..12 {
        let (name, off) = (MAG_PARAM_NAMES[i], (p[i] - truth[i]).abs());
        assert!(off <= 4.0 * sg[i], "{name}: {} vs {} (σ {})", p[i], truth[i], sg[i]);
        assert!(i < 9 || off < 1.0, "{name}: {} vs {}", p[i], truth[i]);
    }
    assert_eq!(m.field.expected_ut, Some(48.0));
    assert_eq!(m.poses.len(), 30, "each pose's field is judged");
    // No steel near the simulator: whatever the fit leaves (here soft iron may not be
    // claimed, and its spread of |m| stays), no pose is named.
    assert!(m.poses.iter().all(|p| p.disturbed.is_none()), "{:?}", m.warnings);
    // The session keeps the field's samples: a headless refit gives the wizard's magnetometer.
    let cli = refit(&h.state().session.path_in(dir.path()));
    let cm = cli.magnetometer.expect("refit fits the magnetometer too");
    assert_eq!(cm.params, m.params);
    assert_eq!(cm.coverage, m.coverage);
    // The Results step shows it.
    h.get_by_label_contains("Dip (inclination) per still pose");
    h.get_by_label_contains("inclination measured / expected");
}

#[test]
fn the_magnetometer_screen_refits_as_the_hand_turns_until_every_gate_passes() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(app(settings(dir.path()), vec![]));
    to_capture(&mut h);
    // The Capture sphere shows the field's coverage on request.
    h.get_by_label("field coverage").click();
    h.run_steps(2);
    assert!(h.state().capture_shows_field);
    h.get_by_label("gravity").click();
    h.run_steps(2);
    assert!(!h.state().capture_shows_field);
    // The step list's button opens the screen; the virtual hand turns on by itself.
    h.get_by_label("Magnetometer").click();
    h.run_steps(2);
    assert!(h.state().mag_screen.is_some());
    assert!(
        step_until(&mut h, 6000, |a| a.mag_screen.as_ref().is_some_and(|s| s.done)),
        "not every gate passed: {:?}",
        h.state().mag_screen.as_ref().and_then(|s| s.result.as_ref().map(|c| (c.coverage, c.warnings.clone())))
    );
    let s = h.state().mag_screen.clone().unwrap();
    assert!(s.fits >= 2, "the fit re-ran as points arrived: {} fits", s.fits);
    assert!(s.passes());
    let c = s.result.unwrap();
    let truth = plumb::calib::simulate::random_mag_truth(h.state().settings.sim_seed).to_array();
    let p = c.params.to_array();
    for i in 9..12 {
        assert!(
            (p[i] - truth[i]).abs() < 4.0 * c.sigma[i].max(0.05),
            "{}: {} vs {}",
            MAG_PARAM_NAMES[i],
            p[i],
            truth[i]
        );
    }
    h.get_by_label_contains("every gate passed");
    h.get_by_label("Close").click();
    h.run_steps(2);
    assert!(h.state().mag_screen.is_none());
}
