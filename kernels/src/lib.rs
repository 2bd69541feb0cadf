//! WGSL compute kernels: not yet written (issue 4). The CPU engine is the reference.
