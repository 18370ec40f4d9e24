# REMUS 100 nominal model for the laws: the paper's structure, eqs. (1)-(2), fitted to
# Fossen's truth model (the simulator's remus100-fossen-2021) about straight cruise at
# u0 = 1.5 m/s, with the rudder and propeller the allocation inverts.
# tests/test_nominal_models.py recomputes every fitted number below from the coefficients.
#
# Source: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.,
# Wiley 2021, sec. 8.4, as coded in his PythonVehicleSimulator (MIT licence),
# vehicles/remus100.py (github.com/cybergalactic/PythonVehicleSimulator, commit 7e1db8e:
# S_fin = 0.00665 m^2, a 15 deg rudder, 0.1 s rudder lag) and lib/gnc.py (crossFlowDrag,
# Hoerner, forceLiftDrag), with the simplifications the simulator's truth file lists.
# Horizontal plane (w = p = q = 0: angle of attack 0, no roll from z_g), velocities relative
# to the water:
#   (m - X_udot) u' = (1 - t) T + X_hull(u, v) - (m - X_udot)/T_surge e^(-3U) u + m v r
#   (m - Y_vdot) v' = -(m - Y_vdot)/T_sway e^(-3U) v + Y_cf(v, r) - m u r + Y_rudder
#   (Iz - N_rdot) r' = -(Iz - N_rdot)/T_yaw r + N_cf(v, r) + x_r Y_rudder
# with U = |(u, v)|, T_surge = T_sway = 20 s, T_yaw = 1 s, the added-mass Coriolis terms set
# to zero in that code (Munk moment included: it "can destabilise the model"),
# X_hull = -0.5 rho Cd pi b^2 U u (Cd = 0.42 on the frontal area, Allen et al. 2000), and the
# strip-theory cross-flow drag over the hull, x in [-L/2, L/2]:
#   Y_cf = -0.5 rho d Cd2D int (v + x r)|v + x r| dx,  N_cf = -0.5 rho d Cd2D int x (..) dx
# integrated exactly, as the simulator's truth does (PythonVehicleSimulator sums 21 strips
# of width L/20, the hull 5 % long). Cd2D = 1.1977 (Hoerner's curve at B/2T = 0.5, gnc.py).
# rho = 1026 kg/m^3, L = 1.6 m, d = 0.19 m.
#
# Inertia (no fit): prolate spheroid, a = L/2 = 0.8 m, b = d/2 = 0.095 m:
#   m = 4/3 pi rho a b^2 = 31.0294 kg, Iz = m (a^2 + b^2)/5 = 4.02777 kg m^2;
#   Lamb's k-factors (e = sqrt(1 - (b/a)^2) = 0.992924, alpha0 = 0.0526485,
#   beta0 = 0.973676): k1 = 0.0270359, k2 = 0.948702, k' = 0.850647;
#   X_udot = -m k1 = -0.838909 kg, Y_vdot = -m k2 = -29.4376 kg, N_rdot = -k' Iz = -3.42621
#   kg m^2 (Fossen's spheroid has Iy = Iz). m - X_udot = 31.8683, m - Y_vdot = 60.4670,
#   Iz - N_rdot = 7.45398.
#
# Surge, Xu: SECANT at u0 of the surge drag (rudder centred):
#   X(u0) = -0.5 * 1026 * 0.42 * pi * 0.095^2 * 1.5^2 - 31.8683/20 * e^(-4.5) * 1.5
#         = -13.7450 - 0.0266 = -13.7716 N,   Xu = X(u0)/u0 = -9.18107 kg/s
#   Why: eq. (2) has no constant term and the cruise drag is not zero, so only the secant
#   reproduces the cruise thrust the law feeds forward; the tangent (-18.4 kg/s) would double
#   it. The linear model under-predicts drag above u0 (its top speed at 1525 rpm is 3.03 m/s,
#   the truth's 2.55 m/s).
#   Coupling: the truth's m v r = 31.03 v r against the structure's a23 = m - Y_vdot = 60.47.
#
# Sway and yaw, Yv and Nr: SECANT through straight cruise (v = r = 0) and the truth's steady
# full-rudder turn at u0, v* = -0.170010 m/s, r* = 0.0775259 rad/s (R = u0/r* = 19.348 m; the
# steady sway and yaw equations above with u = u0, delta = 15 deg, solved numerically). All
# of the sway damping force at the turn goes to v, all of the yaw damping moment to r:
#   Yv = [-(60.4670/20) e^(-3U*) v* + Y_cf(v*, r*)] / v* = (0.00555 + 5.63815) / -0.170010
#      = -33.1963 kg/s                                         (U* = |(u0, v*)|)
#   Nr = [-7.45398 r* + N_cf(v*, r*)] / r* = (-0.57788 - 1.05038) / 0.0775259
#      = -21.0028 kg m^2/s
#   Why not the tangent at v = r = 0 (Yv = -0.0336, Nr = -7.454): the cross-flow drag has
#   zero slope there, yet it is nearly all of the sway damping at speed (the linear terms fade
#   as e^(-3U)); the tangent model would have an undamped sway. The secant matches the
#   truth's damping at the turn and over-states it for small v, r.
# Coupling terms are fixed by the inertias, eq. (2): a13 = X_udot - m = -31.8683 (truth -m =
# -31.03; M2 a13 = -0.527 against the truth's -0.513), a12 = Y_vdot - X_udot = -28.5987
# (truth 0: Fossen removed the yaw Munk moment). This is the largest error of the fit: at the
# turn a12 u0 v* = +7.29 N m, 4.5 times the rudder's full moment, and the laws' feedforward
# -a12 u v asks for it. It cannot be fitted away: with the inertias matched a12 is
# (m - X_udot) - (m - Y_vdot), and the laws' yaw divisor at u = ud equals -a12 M2 ud, so
# a12 -> 0 would make the laws singular. The fitted model is directionally unstable at u0
# (so is the paper's Table 1 set); the laws do not need it stable.
# Dropped: the rudder's sway force (2.01 N at full rudder, 1.5 m/s; eq. (2) has no sway
# input) and its surge drag -0.5 rho U^2 A_r CL delta^2 (0.53 N).
name: remus100-fossen-2021
description: REMUS 100 nominal for the laws, linear fit of Fossen 2021 at 1.5 m/s, rudder and propeller
source: Fossen 2021 sec. 8.4 and PythonVehicleSimulator remus100.py (coefficients, fit in the comments); Allen et al. 2000
m_kg: 31.0294
Iz_kg_m2: 4.02777
Xu_kg_s: -9.18107
Yv_kg_s: -33.1963
Nr_kg_m2_s: -21.0028
Xudot_kg: -0.838909
Yvdot_kg: -29.4376
Nrdot_kg_m2: -3.42621
# Limits come from the actuators below (speed dependent), not from constant force limits.
tau_u_max_N: null
tau_r_max_Nm: null
speed_min_m_s: 0.2
# REMUS 100 top speed 2.5 m/s at 1525 rpm (Allen et al. 2000; the truth gives 2.55 m/s).
speed_max_m_s: 2.5
actuators:
  # remus100.py: deltaMax_r = 15 deg; Y_rudder = -0.5 rho U^2 A_r CL_delta delta with
  # A_r = 2 S_fin = 2 * 0.00665 m^2, CL_delta = 0.5, at x_r = -L/2 = -0.8 m, so
  # N = x_r Y_rudder = N_delta U^2 delta, N_delta = 0.5 * 1026 * 0.0133 * 0.5 * 0.8
  # = 2.72916 kg/rad (positive angle, positive moment). The allocation uses the surge speed
  # for U (u^2 is 1.3 % below U^2 at the full-rudder turn). Authority 0.179 / 0.714 / 1.608 N m at
  # 0.5 / 1.0 / 1.5 m/s.
  rudder_max_deg: 15.0
  rudder_N_delta_kg_rad: 2.72916
  rudder_time_constant_s: 0.1          # remus100.py T_delta
  shaft_speed_max_rpm: 1525.0          # remus100.py nMax (Allen et al. 2000)
  # remus100.py lets the shaft brake in reverse; a REMUS does not normally reverse.
  reverse_allowed: false
  # Wageningen-type propeller of remus100.py: D = 0.14 m, K_T0 = 0.4566 at J = 0 and
  # K_Tmax = 0.1798 at Ja_max = 0.6632 (MSS wageningen(J, 1, 0.718, 3)), linear in between:
  #   Kn = rho D^4 K_T0 = 1026 * 0.14^4 * 0.4566 = 0.179968 N s^2
  #   Ku = rho D^3 (K_Tmax - K_T0)/Ja_max = 1026 * 0.14^3 * (-0.2768/0.6632) = -1.17504 N s^2/m
  # thrust deduction t = 0.1, wake fraction w = 0.056 (Va = 0.944 U there, 0.944 u_r in the
  # simulator; the allocation uses the measured surge speed). Cruise at 1.5 m/s needs 896 rpm;
  # 1525 rpm holds 2.55 m/s.
  thrust_Kn_N_s2: 0.179968
  thrust_Ku_N_s2_m: -1.17504
  thrust_deduction: 0.1
  wake_fraction: 0.056
  shaft_time_constant_s: 1.0           # remus100.py T_n
