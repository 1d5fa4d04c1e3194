//! Readers and writers of files.

pub mod bag;
pub mod catalogue;
pub mod certificate;
pub mod comparison;
pub mod export;
pub mod export_mag;
pub mod home;
pub mod noise;
pub mod noise_run;
pub mod pdf;
pub mod read_error;
pub mod register;
pub mod report;
pub mod result_file;
pub mod result_mag;
pub mod session;
pub mod spec;
pub mod text;
