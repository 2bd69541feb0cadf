//! One module per command.

pub mod bench;
pub mod cpg;
pub mod docs;
pub mod envelope;
pub mod evaluate;
pub mod experiment;
pub mod export;
pub mod model;
pub mod optimize;
pub mod sensitivity;
pub mod simulate;
pub mod terrain;
