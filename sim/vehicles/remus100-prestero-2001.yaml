# REMUS 100 truth model after Prestero (2001), horizontal plane (w = p = q = 0, constant depth).
#
# Source of the hydrodynamic coefficients: T. Prestero, "Verification of a six-degree of
# freedom simulation model for the REMUS autonomous underwater vehicle", MS thesis, MIT/WHOI,
# 2001, coefficient tables of ch. 4-5 (checked against two independent transcriptions of
# his tables, which agree). His equations are used
# as written (sim/truth/params.py, PresteroHydro); no added-mass Coriolis matrix is added,
# because Y_ur, N_ur, N_uv, X_vr and X_rr already contain the added-mass cross terms and the
# fin/body lift. Sign convention as his: positive rudder gives a negative yaw moment
# (N_uudr < 0); the plant's rudder command is flipped so that +1 still turns to starboard.
# Hydrodynamics act on the velocity relative to the water. His equations hold for forward
# motion; they are used as written at any u_r (e.g. the rudder term u_r^2 delta keeps its
# sign in reverse flow), which matters only for an unpowered vehicle drifting backwards.
#
# Check (tests/test_truth_prestero.py): with the rudder held every term scales with u^2, so
# the steady turn radius u/r does not depend on speed: 6.03 m at 13.6 deg, 8.78 m at 4 deg.
name: remus100-prestero-2001
model: prestero-2001
description: REMUS 100, Prestero's 2001 coefficients and equations, rudder and propeller
source: Prestero 2001 (hydrodynamics, rudder limit, thrust datum); Fossen 2021 / PythonVehicleSimulator (actuator lags, propeller K_T(J)); Allen et al. 2000 (shaft speed limit, propeller)
prestero:
  m_kg: 30.48              # Prestero 2001, vehicle mass
  Iz_kg_m2: 3.45           # Prestero 2001, yaw moment of inertia
  X_udot_kg: -0.93         # Prestero 2001, added mass
  Y_vdot_kg: -35.5         # Prestero 2001, added mass
  N_rdot_kg_m2: -4.88      # Prestero 2001, added mass
  Y_rdot_kg_m: 1.93        # Prestero 2001, added mass (Y_rdot = N_vdot)
  N_vdot_kg_m: 1.93        # Prestero 2001, added mass
  X_uu_kg_m: -1.62         # Prestero 2001, axial drag X_u|u|
  X_vr_kg: 35.5            # Prestero 2001, added-mass cross term
  X_rr_kg_m: -1.93         # Prestero 2001, added-mass cross term
  Y_vv_kg_m: -1310.0       # Prestero 2001, cross-flow drag Y_v|v|
  Y_rr_kg_m: 0.632         # Prestero 2001, cross-flow drag Y_r|r|
  Y_uv_kg_m: -28.6         # Prestero 2001, body lift and fin lift
  Y_ur_kg: 5.22            # Prestero 2001, added mass cross term and fin lift
  Y_uudr_kg_m: 9.64        # Prestero 2001, rudder lift
  N_vv_kg: -3.18           # Prestero 2001, cross-flow drag N_v|v|
  N_rr_kg_m2: -94.0        # Prestero 2001, cross-flow drag N_r|r|
  N_uv_kg: -24.0           # Prestero 2001, body and fin lift, Munk moment
  N_ur_kg_m: -2.00         # Prestero 2001, added mass cross term and fin lift
  N_uudr_kg: -6.15         # Prestero 2001, rudder moment (his sign: N_uudr < 0)
rudder:
  limit_deg: 13.6          # Prestero 2001, rudder limit of his model
  time_constant_s: 0.1     # Fossen, PythonVehicleSimulator remus100.py (T_delta) and MSS
  rate_limit_deg_s: 30.0   # no source: a typical small-servo figure (20-40 deg/s); PVS has none
propeller:
  max_rpm: 1525.0          # Allen, Vorus, Prestero, OCEANS 2000: 2.5 m/s at 1525 rpm (REMUS 100)
  time_constant_s: 1.0     # PythonVehicleSimulator remus100.py, T_n = 1.0 s
  reverse: false           # a REMUS does not normally reverse
  diameter_m: 0.14         # 5.5 in propeller, Allen et al. 2000 (as in remus100.py, D_prop)
  kt0: 0.4566              # remus100.py: wageningen(0, 1, 0.718, 3), K_T at J = 0
  kt_slope: -0.4173703257  # remus100.py: (KT_max - KT_0) / Ja_max = (0.1798 - 0.4566) / 0.6632
  wake_fraction: 0.056     # Allen et al. 2000 (remus100.py: V_a = 0.944 U)
  thrust_deduction: 0.0    # Prestero's thrust term is the net propulsive force: no deduction
  rho_kg_m3: 1026.0        # sea water, as in remus100.py
  # Thrust map calibrated to Prestero's datum: his propeller thrust of 3.86 N at 1500 rpm
  # balances his axial drag X_uu at 1.54 m/s (1.62 * 1.54^2 = 3.84 N). The K_T(J) line's
  # shape is Fossen's; its scale s = 0.0553 is solved on load so that T(1500 rpm, 1.54 m/s)
  # = 3.86 N (bollard thrust at 1500 rpm: 6.22 N). Steady speed: 1.543 m/s at 1500 rpm,
  # top speed 1.568 m/s at 1525 rpm (slower than a REMUS 100's 2.5 m/s: his drag and thrust
  # datum, not Allen's propeller, set it).
  calibration_thrust_N: 3.86      # Prestero 2001, propeller thrust X_prop
  calibration_rpm: 1500.0         # Prestero 2001, at 1500 rpm
  calibration_speed_m_s: 1.54     # Prestero 2001, at 1.54 m/s
