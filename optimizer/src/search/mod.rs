//! The search mathematics, apart from any campaign: the space of searched values and its unit
//! box, CMA-ES with IPOP restarts and learning-rate adaptation, the convex quadratic surrogate of
//! the trust-region refinement, the small dense linear algebra they share, and the seeded random
//! streams split by purpose.

pub mod cmaes;
pub mod linalg;
pub mod lra;
pub mod refine;
pub mod rng;
pub mod space;
