//! The executable and the tests link gcc's static unwinder (see `build.rs`): a panic must
//! still unwind, run destructors and reach `join` or `catch_unwind`, since the worker and
//! the readers rely on a panicking thread being reported rather than aborting the process.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

struct Flag(Arc<AtomicBool>);

impl Drop for Flag {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

#[test]
fn a_panic_unwinds_through_frames_and_runs_destructors() {
    let dropped = Arc::new(AtomicBool::new(false));
    let d = dropped.clone();
    let joined = std::thread::spawn(move || {
        let _guard = Flag(d);
        // Through Plumb's own code too (which links this test with the library's unwinder).
        fn deep(n: usize) -> usize {
            if n == 0 { panic!("deep enough") } else { deep(n - 1) + plumb::calib::detect::window_samples(0.0, 1.0) }
        }
        deep(20)
    })
    .join();
    assert!(joined.is_err(), "the panic was not reported by join");
    assert!(dropped.load(Ordering::SeqCst), "the destructor did not run while unwinding");
    let caught = std::panic::catch_unwind(|| -> u32 { panic!("caught") });
    assert!(caught.is_err());
}
