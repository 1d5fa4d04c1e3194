//! imu_tk's `.calib` text on any input: both triads' readers give parameters or a reason,
//! never a panic, and finite parameters whenever they give any.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(p) = plumb::io::export::read_imutk(text, "fuzz.calib") {
        assert!(p.to_array().iter().all(|v| v.is_finite()), "{p:?}");
    }
    if let Ok(p) = plumb::io::export::read_imutk_gyro(text, "fuzz.calib") {
        assert!(p.to_array().iter().all(|v| v.is_finite()), "{p:?}");
    }
});
