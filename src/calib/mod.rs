//! Pure numerics: no egui, no threads, no I/O.

pub mod allan;
pub mod capture;
pub mod detect;
pub mod fit;
pub mod gravity;
pub mod gyro;
pub(crate) mod lm;
pub mod model;
pub mod noise;
pub mod pipeline;
pub mod plan;
pub mod reading;
pub mod recording;
pub mod simulate;
pub mod stats;
pub mod times;
pub mod uncertainty;
