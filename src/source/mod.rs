//! Live sample sources: where the data comes from ([`spec::SourceSpec`]) and the line
//! protocol they speak ([`line`](mod@line)).

pub mod line;
pub mod run;
pub mod sample;
pub mod spec;
pub mod virtual_mti;
pub mod xbus;
pub mod xsens;
