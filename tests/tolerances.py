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
    # a pressure computed on a band edge may sit this far outside the bound [Pa]
    # (round-off of an affine map evaluated at 3e5 Pa)
    "bound_slack_pa": 1e-6,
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
    # push test: the arm's angle at the hold vs the probe's target, relative: the contact is a
    # 20 N m/rad spring, so the arm stops short by K / (K + k_c) = 0.3 / 20.3 = 1.5 % at most
    "sim_push_angle_rel": 0.02,
    # step test with the default hysteresis, miss at 90 deg [deg]: Fig. 7 shows about 5 deg
    # (3-5 deg over the range); the band says the PI sizing still lands in Fig. 7's range
    # with a factor of about 1.6 either way, not that it matches a closed form (tested apart)
    "sim_hyst_miss_90_deg": (2.0, 8.0),
    # plant branch gap of the PI loop vs eq (2)'s closed form, relative: both settle 4 s
    # (40+ regulator lags, 20+ arm time constants); measured 2e-11
    "sim_hyst_gap_rel": 1e-6,
    # pressure-dependent lag: first sample at or above a fraction of the step vs the exact
    # ODE time [steps]: sampling makes it up to one step late and the exact-increment update
    # takes tau(p) at the start of each step (slightly early); measured -0.34..+0.63 steps
    "sim_lag_time_steps": 1.0,
    # oscillation period from zero crossings sampled at 1 ms, relative: each crossing is up to
    # one dt late, over about 15 periods of 0.19 s (1e-3 / 2.8 s = 3.6e-4), plus RK4's phase
    # error ((w h)^4 / 120 = 1e-8)
    "sim_period_rel": 1e-3,
    # open-loop run settled for 2 s vs eq (2) [deg]: the arm's transient decays as
    # exp(-b t / (2 J)) = 2e-6 of a 24.5 deg step after 2 s (5e-5 deg)
    "sim_settle_2s_deg": 2e-4,
    # cubic spring fit of noise-free data read back through CSV and TOML, relative: the CSV's
    # 9 significant digits (1e-9), amplified by the cubic least squares' conditioning
    "sim_calib_noiseless_rel": 1e-6,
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
    # MPC prediction model (one 10 ms period) against a fine ODE solve of the same physics,
    # for realistic steps (|u - p| <= 30 kPa): the discretisation holds K at the mean
    # pressure and moves the equilibrium linearly (measured worst 5e-4 rad, 0.11 rad/s, 3 Pa)
    "mpc_step_angle_abs": 1e-3,
    "mpc_step_omega_abs": 0.2,
    "mpc_step_pressure_abs": 10.0,
    # model Jacobians / condensed sensitivities vs central finite differences, relative
    # to the largest entry (FD truncation and rounding, not model error)
    "mpc_fd_rel": 1e-5,
    # offset-free steady state: two encoder counts at 2000 P/R x4 (0.045 deg each) [deg]
    "mpc_offset_free_deg": 0.09,
    # offset state vs the true constant load torque after settling [N m] (5 % of 0.02)
    "mpc_load_estimate_abs": 1e-3,
    # LTV vs NMPC plans on a small-signal step (1 deg, 0.01 N m/rad), relative to the
    # plan's response: the linearisations differ at second order (a few % at 1 deg)
    "mpc_small_signal_rel": 0.02,
    # a fallback or an accepted command against the hard limits [Pa] (exact clip)
    "mpc_limit_pa": 1e-6,
    # rig contract: a measured pressure vs its command after settling [Pa]; the regulator
    # (30 ms lag) has settled to < 1e-5 after 0.4 s, so this is the sensor noise and the
    # 1-2 ms age of the sample on the wire (5 kPa = 1.7 % of 300 kPa)
    "rig_pressure_track_pa": 5e3,
    # rig selftest/contract: "vented" / "at rest" means below this [Pa]
    "rig_vented_pa": 10e3,
    # qrqp (active set, exact) vs OSQP at eps 1e-7 on the same condensed QP [Pa]; the QP's
    # condition (about 1e5) times eps in bar bounds it near 1 kPa, measured 6 Pa
    "mpc_qp_backends_pa": 100.0,
    # NMPC's NLP: IPOPT (tol 1e-8) vs SQP to convergence on OSQP at eps 1e-9 [Pa]
    # (measured 0.01 Pa)
    "mpc_nlp_pa": 1.0,
}
