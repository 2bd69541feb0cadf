//! One module per command.

pub mod bench;
pub mod cpg;
pub mod experiment;
pub mod model;
pub mod simulate;
pub mod terrain;
