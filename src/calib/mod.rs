//! Pure numerics: no egui, no I/O, and no threads of its own.
//!
//! The rule on threads: a loop that is data-parallel (the sliding variance of the detector,
//! the k sweep, the gyroscope's turns, the Allan sums, the time checks) runs on rayon's
//! **global pool**, which is the caller's to size and name (`main` names its threads
//! `plumb-pool-N`; a caller that wants another pool runs the call inside
//! `ThreadPool::install`). No module here spawns a thread, keeps a pool or any other global
//! state, and every parallel loop combines its pieces in a fixed order, so a result is the
//! same bit for bit on any number of threads (the tests run the pipeline on one thread and
//! on several and compare).

pub mod allan;
pub mod capture;
pub mod conformity;
pub mod detect;
pub mod fit;
pub mod gravity;
pub mod gyro;
pub mod known;
pub(crate) mod lm;
pub mod mag;
pub mod model;
pub mod noise;
pub mod orientations;
pub mod pipeline;
pub mod plan;
pub mod reading;
pub mod recording;
pub mod simulate;
pub mod stats;
pub mod times;
pub mod uncertainty;
pub mod vector;
