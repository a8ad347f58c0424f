"""Per-entry units of the eta-ordered vectors ``[x, y, z, phi, theta, psi]`` (FMI units are per scalar)."""

#: The ``valid`` output of a state source (plant, reference): 1 in every sample it publishes, so a
#: master's connector that still holds 0 marks data that never came from it (a master that starts
#: every connector at zero and exchanges nothing before the first step, as FMPy's simulate_ssp).
VALID_DOC = "1 in every published sample (0: not yet received from this component)"

ETA_UNITS = {
    "eta": ("m",) * 3 + ("rad",) * 3,
    "eta_dot": ("m/s",) * 3 + ("rad/s",) * 3,
    "eta_ddot": ("m/s2",) * 3 + ("rad/s2",) * 3,
    "tau": ("N",) * 3 + ("N.m",) * 3,
}
