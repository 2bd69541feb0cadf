//! The experiments both front ends present (the CLI's `experiment`, Python's functions), each
//! returning a serialisable value with its own pictures: the reflex ablation of §4, the
//! envelope (how far each table reaches per disturbance), the basin's sensitivity to the
//! unstated values, and section 3's analyses.

pub mod ablation;
pub mod envelope;
pub mod section3;
pub mod sensitivity;
