"""The one tolerance table of the test suite. Add an entry here rather than a literal in a test.

Each entry says what it bounds and why it is that size.
"""

TOL = {
    # closed form vs closed form (same maths, different order of operations)
    "closed_form_rel": 1e-12,
    # CasADi pressure solve vs closed form, relative (issue 2 asks 1e-6)
    "casadi_vs_closed_rel": 1e-6,
    # envelope edges, CasADi vs closed form [N m/rad]
    "envelope_abs": 1e-6,
    # brute-force grid checks: half a grid cell of the pressure grid, in stiffness [N m/rad]
    "bruteforce_k_abs": 2e-3,
    # brute-force grid checks in angle [rad]
    "bruteforce_theta_abs": 2e-3,
}
