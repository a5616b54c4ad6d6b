//! The simulated pick-and-place world: impedance-controlled end effector, Franka Hand, objects; deterministic, stepped in simulated time.
