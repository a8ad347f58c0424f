"""A vehicle from its URDF: airframe checks, Pinocchio dynamics in the paper's coordinates, rotor
allocation, and the rigid-body plant integrator. No co-simulation lives here."""
