# REMUS 100 nominal model for the laws: the paper's structure, eqs. (1)-(2), fitted to
# Prestero's truth model (the simulator's remus100-prestero-2001) about straight cruise at
# u0 = 1.5 m/s, with the rudder and propeller the allocation inverts.
# tests/test_nominal_models.py recomputes every fitted number below from the coefficients.
#
# Source of every truth coefficient: T. Prestero, "Verification of a six-degree of freedom
# simulation model for the REMUS autonomous underwater vehicle", MS thesis, MIT/WHOI, 2001,
# coefficient tables (ch. 4-5). Horizontal plane (w = p = q = 0), his equations as written:
#   (m - X_udot) u' = X_uu u|u| + (m + X_vr) v r + X_rr r^2 + T
#   (m - Y_vdot) v' - Y_rdot r' = Y_vv v|v| + Y_rr r|r| + Y_uv u v + (Y_ur - m) u r
#                                 + Y_uudr u^2 dr
#   -N_vdot v' + (Iz - N_rdot) r' = N_vv v|v| + N_rr r|r| + N_uv u v + N_ur u r + N_uudr u^2 dr
# with X_uu = -1.62 kg/m, X_vr = 35.5, X_rr = -1.93, Y_vv = -1310, Y_rr = 0.632, Y_uv = -28.6,
# Y_ur = 5.22, Y_uudr = 9.64, N_vv = -3.18, N_rr = -94.0, N_uv = -24.0, N_ur = -2.00,
# N_uudr = -6.15, Y_rdot = N_vdot = 1.93 (SI units, rad).
#
# Inertia (no fit): m, Iz and the added masses are Prestero's. m - X_udot = 31.41 kg,
# m - Y_vdot = 65.98 kg, Iz - N_rdot = 8.33 kg m^2. The structure has no off-diagonal added
# mass: Y_rdot = N_vdot = 1.93 kg m is dropped (8 % of sqrt(65.98 * 8.33) = 23.4 kg m).
#
# Surge, Xu: SECANT of X_uu u|u| at u0: Xu = X_uu u0 = -1.62 * 1.5 = -2.43 kg/s.
#   Why: at cruise the drag is not zero (3.645 N) and eq. (2) has no constant term, so only
#   the secant reproduces the cruise drag the law feeds forward (-Xu u). The tangent
#   (2 X_uu u0 = -4.86 kg/s) would ask for twice the cruise thrust. The secant under-predicts
#   drag above u0 and over-predicts it below (0.5 m/s: 1.215 N for the truth's 0.405 N).
#   Coupling: the truth's (m + X_vr) = 65.98 equals the structure's a23 = m - Y_vdot = 65.98.
#   Dropped: X_rr r^2 (-0.12 N at the turn below).
#
# Sway and yaw, Yv and Nr: SECANT through straight cruise (v = r = 0) and the truth's steady
# full-rudder turn at u0, v* = -0.090211 m/s, r* = 0.248657 rad/s (R = u0/r* = 6.0324 m; the
# steady sway and yaw equations above with u = u0, dr = 13.6 deg, solved numerically):
#   Yv = Y_uv u0 + Y_vv |v*| = -42.9 - 1310 * 0.090211 = -161.077 kg/s
#   Nr = N_ur u0 + N_rr |r*| = -3.0 - 94.0 * 0.248657 = -26.3738 kg m^2/s
#   Why not the tangent at v = r = 0 (Yv = Y_uv u0 = -42.9, Nr = N_ur u0 = -3.0): the
#   quadratic cross-flow terms have zero slope there but dominate any turn (at the turn
#   Y_vv v|v| = 10.66 N against Y_uv u v = 3.87 N; N_rr r|r| = -5.81 N m against
#   N_ur u r = -0.75 N m), and with the tangent values the model's Munk moment a12 u v
#   outweighs its yaw damping (directionally unstable, no steady turn of the right sign).
#   The secant matches the truth's damping at the turn and over-states it for small v, r.
#   With it the fitted model's own full-rudder turn at u0 is R = 5.12 m (truth 6.03 m).
# Coupling terms are fixed by the inertias, eq. (2): a13 = X_udot - m = -31.41 (truth
# Y_ur - m = -25.26), a12 = Y_vdot - X_udot = -34.57 (truth N_uv = -24.0, which holds fin
# lift as well). Dropped: Y_rr r|r|, N_vv v|v| (0.04 N and 0.03 N m at the turn) and the
# rudder's sway force Y_uudr u^2 dr (5.15 N at the turn): eq. (2) has no sway input.
name: remus100-prestero-2001
description: REMUS 100 nominal for the laws, linear fit of Prestero 2001 at 1.5 m/s, rudder and propeller
source: Prestero 2001 (coefficients, fit in the comments); Allen et al. 2000 (rpm limit); Fossen PythonVehicleSimulator (lags, K_T(J) shape)
m_kg: 30.48
Iz_kg_m2: 3.45
Xu_kg_s: -2.43
Yv_kg_s: -161.077
Nr_kg_m2_s: -26.3738
Xudot_kg: -0.93
Yvdot_kg: -35.5
Nrdot_kg_m2: -4.88
# Limits come from the actuators below (speed dependent), not from constant force limits.
tau_u_max_N: null
tau_r_max_Nm: null
# What guidance may plan for this vehicle (chosen for its rudder and propeller, not fitted;
# the planner keeps 0.05 m/s from each end of the speed range):
# - turn_radius_min 8.0 m: the truth's steady turn is R = 6.04 m at full rudder (13.6 deg),
#   6.50 m at 11 deg, 6.83 m at 9.5 deg, 7.22 m at 8 deg, at any speed (experiments/realism.py
#   turn_radius_m). The planner's minimum-jerk spline rounds the curvature steps of its
#   pinned path, so the reference turns down to about 0.85 of the floor (6.8 m on the shipped
#   missions, tests/test_turn_radius.py): 8 m keeps it above the full-rudder turn with about
#   a third of the rudder left for the laws' corrections. Without it the planner's tightest
#   turn is v_lo^2 / (0.7 * 0.2 m/s^2) = 0.45 m at 0.25 m/s (the hairpin mission's U-turn)
#   and its 10 m hairpins are 5 m turns, which this REMUS overshoots by metres.
# - speed_max 1.35 m/s (cruise 1.3 m/s): top speed at 1525 rpm is 1.568 m/s (T(n, u) = -X_uu
#   u^2). At 1.5 m/s the propeller has 0.45 N (0.014 m/s^2) above the drag and 0.25 N when
#   crabbing in a 0.3 m/s cross current (water speed 1.53 m/s); at 1.3 m/s 1.67 N
#   (0.053 m/s^2), 1.47 N in that current: margin for the laws to catch up and correct.
#   (Thrust range from the actuators below, drag X_uu u^2.)
speed_min_m_s: 0.2
speed_max_m_s: 1.35
turn_radius_min_m: 8.0
# The gains that fly this vehicle (used unless --gains is given; how they were chosen is in
# the file). An identified nominal of the same truth: remus100-prestero-2001-identified.yaml.
gains: gains-remus100-prestero-2001
actuators:
  # Prestero's rudder limit and N_uudr: his positive rudder angle gives a negative yaw
  # moment. Authority |N_uudr| u^2 dr_max = 0.365 / 1.460 / 3.285 N m at 0.5 / 1.0 / 1.5 m/s.
  rudder_max_deg: 13.6
  rudder_N_delta_kg_rad: -6.15
  # Servo lag: the 0.1 s first-order rudder of Fossen's PythonVehicleSimulator and MSS
  # (Prestero models none).
  rudder_time_constant_s: 0.1
  # REMUS 100 propeller limit: Allen, Vorus, Prestero, "Propulsion system performance
  # enhancements on REMUS AUVs", OCEANS 2000.
  shaft_speed_max_rpm: 1525.0
  reverse_allowed: false
  # Thrust map as in the simulator's truth: the linear K_T(J) line of Fossen's REMUS 100
  # (remus100.py: D = 0.14 m, K_T0 = 0.4566, dK_T/dJ = (0.1798 - 0.4566)/0.6632 = -0.41737,
  # wake fraction 0.056) scaled by s to Prestero's one thrust figure, 3.86 N at 1500 rpm and
  # 1.54 m/s (his X_prop: the self-propelled cruise, it balances X_uu u|u| there), t = 0
  # (his thrust is net). With n = 25 rev/s and u_a = 0.944 * 1.54 m/s:
  #   s = 3.86 / (rho D^4 K_T0 n^2 + rho D^3 dK_T/dJ u_a n) = 3.86 / 69.774 = 0.0553212
  #   Kn = s rho D^4 K_T0 = 0.0553212 * 1026 * 0.14^4 * 0.4566 = 0.00995604 N s^2
  #   Ku = s rho D^3 dK_T/dJ = 0.0553212 * 1026 * 0.14^3 * -0.41737 = -0.0650046 N s^2/m
  # Bollard thrust at 1500 rpm 6.22 N; at 1.5 m/s the range is -0.21 .. 4.09 N, and cruise
  # needs 1458 rpm (96 % of the limit): little surge authority above cruise, as on this REMUS.
  thrust_Kn_N_s2: 0.00995604
  thrust_Ku_N_s2_m: -0.0650046
  thrust_deduction: 0.0
  wake_fraction: 0.056
  # Shaft lag 1.0 s: Fossen's PythonVehicleSimulator (0.1 s there gave a spurious response).
  shaft_time_constant_s: 1.0
