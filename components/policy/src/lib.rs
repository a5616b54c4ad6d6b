//! The MUDS policy core: Gaussian processes, minimum-uncertainty inference, corrections and the DMP baseline; pure math, no I/O.
