# REMUS 100 truth model after Fossen (2021), restricted to surge, sway and yaw.
#
# Sources: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.,
# Wiley 2021, sec. 8.4 (REMUS 100); his PythonVehicleSimulator, remus100.py and gnc.py
# (MIT licence; github.com/cybergalactic/PythonVehicleSimulator, commit 7e1db8e), written
# anew from those equations in sim/truth/hydro.py (_fossen); B. Allen, W. S. Vorus, T.
# Prestero, "Propulsion system performance enhancements on REMUS AUVs", OCEANS 2000.
#
# Derived on load from the geometry, as in remus100.py (sim/truth/params.py, FossenHydro):
# spheroid a = L/2, b = D/2: m = 4/3 pi rho a b^2 = 31.03 kg, Iz = m (a^2 + b^2)/5 = 4.03
# kg m^2; Lamb's k-factors: X_udot = -0.84 kg, Y_vdot = -29.44 kg, N_rdot = -3.43 kg m^2.
#
# Simplifications against his 6-DOF code (everything else as there):
# - surge, sway and yaw only (w = p = q = 0): the 3x3 block diag(m + A11, m + A22, Iz + A66)
#   of his mass matrix; the sway-roll coupling through z_g = 0.02 m is dropped with roll.
#   The added-mass Coriolis terms of these three DOF are zero in his code too (he removes
#   the yaw Munk moment, which "can destabilise the model").
# - axial drag -1/2 rho Cd pi b^2 U_r u_r along the body x axis, where his forceLiftDrag gives
#   -1/2 rho Cd pi b^2 U_r^2 cos(alpha), alpha = atan2(w_r, u_r): equal at zero sideslip in
#   forward flight, and continuous through u_r = 0 (his alpha jumps to pi in reverse).
# - the strip-theory cross-flow drag is integrated exactly over the hull; his crossFlowDrag
#   sums 21 stations of width L/20 (the hull counted 5 % long).
# - propeller advance speed V_a = (1 - w) u_r from the surge speed through the water; his
#   code uses the ground speed U. The propeller roll moment is ignored (no roll).
# - the rudder rate limit below is added; his rudder has only the lag and the angle limit.
# - his MSS remus100.m (2024-25) scales a and b by 1.0096 to m = 31.9 kg and limits the
#   rudder to 20 deg; this file follows the Python code (m = 31.03 kg, 15 deg).
name: remus100-fossen-2021
model: fossen-2021
description: REMUS 100, Fossen's 2021 model (PythonVehicleSimulator remus100.py) in surge, sway and yaw
source: Fossen 2021 sec. 8.4 and PythonVehicleSimulator remus100.py/gnc.py (MIT); Allen et al. 2000
fossen:
  length_m: 1.6            # remus100.py, L (Fossen 2021 sec. 8.4)
  diameter_m: 0.19         # remus100.py, diam
  rho_kg_m3: 1026.0        # remus100.py, rho
  cd_surge: 0.42           # remus100.py, Cd on the frontal area pi b^2, from Allen et al. 2000
  crossflow_cd_2d: 1.1977  # gnc.py Hoerner(B, T) at B/2T = 0.5 (B = T = D), linear interpolation
  T_surge_s: 20.0          # remus100.py, T_surge, low-speed linear damping time constant
  T_sway_s: 20.0           # remus100.py, T_sway
  T_yaw_s: 1.0             # remus100.py, T_yaw (1 s at commit 7e1db8e; 5 s in older versions)
  damping_decay_s_m: 3.0   # remus100.py: surge and sway linear damping times exp(-3 U_r)
  rudder_area_m2: 0.0133   # remus100.py, A_r = 2 * S_fin, S_fin = 0.00665 m^2
  rudder_cl_delta: 0.5     # remus100.py, CL_delta_r, rudder lift coefficient (1/rad)
  rudder_x_m: -0.8         # remus100.py, x_r = -a = -L/2
rudder:
  limit_deg: 15.0          # remus100.py, deltaMax_r (30 deg in older versions, 20 in MSS)
  time_constant_s: 0.1     # remus100.py, T_delta
  rate_limit_deg_s: 30.0   # no source: a typical small-servo figure (20-40 deg/s); PVS has none
propeller:
  max_rpm: 1525.0          # remus100.py nMax; Allen et al. 2000: 2.5 m/s at 1525 rpm
  time_constant_s: 1.0     # remus100.py, T_n (0.1 s gave a spurious response to rpm steps)
  reverse: false           # a REMUS does not normally reverse (remus100.py allows braking)
  diameter_m: 0.14         # remus100.py D_prop: 5.5 in, Allen et al. 2000
  kt0: 0.4566              # remus100.py: wageningen(0, 1, 0.718, 3), 3 blades, BAR 0.718
  kt_slope: -0.4173703257  # remus100.py: (KT_max - KT_0) / Ja_max = (0.1798 - 0.4566) / 0.6632
  wake_fraction: 0.056     # remus100.py: V_a = 0.944 U, Allen et al. 2000
  thrust_deduction: 0.1    # remus100.py, t_prop
  rho_kg_m3: 1026.0        # remus100.py, rho
  thrust_scale: 1.0        # his K_T(J) line as it is
