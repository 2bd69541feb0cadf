//! One module per command.

pub mod bench;
pub mod cpg;
pub mod model;
pub mod simulate;
pub mod terrain;
