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
    # CasADi vs closed-form nearest point [rad, N m/rad]: the CasADi band accepts a root
    # within 1e-9 of the pressure range (3e-4 Pa at 300 kPa), which moves the reachable-angle
    # boundary by c k / ((k1 + k2) r) * 3e-4 Pa = 2.3e-9 rad for the paper's joint
    "nearest_casadi_vs_closed_abs": 1e-8,
    # brute-force grid checks in angle [rad]
    "bruteforce_theta_abs": 2e-3,
    # --- simulator (tests/test_sim_*.py) ---
    # plant settled from rest vs the closed-form forward map [rad]: transient left after
    # 20+ time constants of the damped arm (e^-20 of a radian)
    "sim_static_abs": 1e-7,
    # RK4 energy vs its closed-form amplification |R(i w h)|^2n; round-off over 1e4 steps
    "sim_energy_rel": 1e-9,
    # observed convergence order of the integrator vs the theoretical 4
    "sim_order_abs": 0.3,
    # regulator output vs the closed-form dead time + first-order step response, relative
    "sim_regulator_rel": 1e-9,
    # push test stiffness vs command (issue 3: within 3 %, as Table II)
    "sim_push_rel": 0.03,
    # step test miss without hysteresis [deg] (issue 3: under 0.5 deg)
    "sim_step_miss_deg": 0.5,
    # calibration on synthetic plant data vs the generating parameters, relative
    "sim_calib_rel": 0.01,
    # --- planner (tests/test_planner_*.py) ---
    # open-loop replay of a plan through the plant (no hysteresis, no mismatch) [deg RMS]
    # (issue 4 asks 0.5 deg)
    "plan_open_loop_rms_deg": 0.5,
    # plant at a waypoint's time vs the plan's tolerance band, extra margin [deg]: the
    # regulators' 200 Pa dead-band (0.44 deg/kPa -> 0.09 deg) plus the plant's 1 ms
    # zero-order hold against the plan's first-order hold
    "plan_plant_waypoint_deg": 0.2,
    # the same in stiffness [N m/rad]: 200 Pa on each side moves K* by about 1e-3
    "plan_plant_waypoint_k": 2e-3,
    # a pressure read back from the CSV (9 significant digits), relative
    "plan_csv_rel": 1e-8,
}
