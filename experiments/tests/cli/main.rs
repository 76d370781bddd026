//! The command-line tests, in one binary that runs `raylab` as a user would: each
//! module was a test crate of its own, and one binary links once.

mod common;

mod bench;
mod check;
mod render;
mod run;
mod scenes;
mod shard;
mod stress;
mod trace;
mod usage;
