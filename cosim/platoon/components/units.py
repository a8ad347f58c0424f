"""Per-entry units of the eta-ordered vectors ``[x, y, z, phi, theta, psi]`` (FMI units are per scalar)."""

ETA_UNITS = {
    "eta": ("m",) * 3 + ("rad",) * 3,
    "eta_dot": ("m/s",) * 3 + ("rad/s",) * 3,
    "eta_ddot": ("m/s2",) * 3 + ("rad/s2",) * 3,
    "tau": ("N",) * 3 + ("N.m",) * 3,
}
