//! Gain optimiser: not yet written (issue 5).
