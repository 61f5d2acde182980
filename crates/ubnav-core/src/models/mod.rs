//! Models implementing [`crate::pomdp::Pomdp`]: the UAV navigation and target-finding problem of
//! the paper, and the benchmark problems every POMDP paper reports.

pub mod rocksample;
pub mod tag;
pub mod tiger;
pub mod uav;
