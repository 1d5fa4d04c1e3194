//! The Compare screen driven headless: saved sessions, grouped by label, tested, exported.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::compare_fixture::saved_session;
use common::*;
use egui_kittest::kittest::Queryable;

#[test]
fn compare_screen_groups_by_label_tests_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    for k in 0..3u64 {
        saved_session(dir.path(), &format!("2026120{}-100000", k + 1), "hand", 0.10, k);
        saved_session(dir.path(), &format!("2026121{}-100000", k + 1), "robot", 0.12, 100 + k);
    }
    let csv = dir.path().join("cmp.csv");
    let mut h = harness(app(settings(dir.path()), vec![Some(csv.clone())]));
    h.step();
    h.get_by_label("Compare sessions").click();
    assert!(step_until(&mut h, 200, |a| a.compare.as_ref().is_some_and(|c| c.loading.is_none() && c.rows.len() == 6)));
    h.step();
    assert!(h.query_by_label_contains("put sessions into at least two groups").is_some());
    h.get_by_label("Group by procedure label").click();
    h.step();
    h.step();
    let cmp = h.state().compare.as_ref().unwrap().comparison().unwrap();
    assert_eq!(cmp.names, vec!["robot".to_string(), "hand".to_string()], "newest first");
    let bx_t = &cmp.tests[0].1[6].1;
    assert!(bx_t.significant(0.05), "bx differs by 0.02 m/s²: {bx_t:?}");
    assert!(!cmp.tests[0].1[0].1.significant(0.001), "sx does not differ");
    assert!(h.query_by_label_contains("Table 2 — robot vs hand").is_some());
    // Sorting by procedure puts hand first.
    h.get_by_label("procedure").click();
    h.step();
    h.step();
    assert_eq!(h.state().compare.as_ref().unwrap().rows[0].procedure, "hand");
    h.get_by_label("Export CSV…").click();
    assert!(written(&mut h, &csv));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("param,unit,") && text.contains("\nbx,"), "{text}");
}
