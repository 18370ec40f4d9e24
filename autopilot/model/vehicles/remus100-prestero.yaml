# REMUS 100, horizontal plane, with Prestero's yaw added mass and actuator limits.
#
# Same rigid-body, damping and surge/sway added-mass values as the paper's Table 1, except
#   N_rdot = -4.88 kg m^2   Prestero (2001), "Verification of a six-degree of freedom
#                           simulation model for the REMUS autonomous underwater vehicle",
#                           MIT/WHOI MSc thesis, table of added-mass coefficients (N_rdot).
#                           The paper's -35.5 repeats Y_vdot and is probably a typo.
# Actuator limits (symmetric, applied by the simulator, not known to the laws):
#   tau_u_max_N = 22.0   the force that holds the REMUS 100's documented top speed of
#                        2.5 m/s against this model's linear surge damping:
#                        -X_u * 2.5 = 8.8065 * 2.5 = 22.0 N. Top speed 2.5 m/s at 1525 rpm:
#                        Allen, Vorus, Prestero (2000), "Propulsion system performance
#                        enhancements on REMUS AUVs", OCEANS 2000, as quoted in Fossen's
#                        PythonVehicleSimulator remus100.py.
#   tau_r_max_Nm = 3.4   tail-rudder moment at full deflection and top speed from the rudder
#                        model of Fossen's remus100.py (Handbook of Marine Craft
#                        Hydrodynamics and Motion Control, 2nd ed., 2021, sec. 8.4.2):
#                        0.5 rho U^2 A_r CL_delta delta_max |x_r|
#                        = 0.5 * 1026 * 2.5^2 * (0.10 * 0.05) * 0.5 * (30 deg) * 0.8 m = 3.36 N m.
#                        At lower speed a real rudder gives less (U^2); a constant limit is
#                        the simplest bound consistent with the paper's tau_r input.
name: remus100-prestero
description: REMUS 100 with Prestero's N_rdot = -4.88 kg m^2 and thrust/rudder limits
source: Table 1 of Elmokadem et al. 2017; Prestero 2001 (N_rdot); Allen et al. 2000 and Fossen 2021 (limits)
m_kg: 30.48
Iz_kg_m2: 3.45
Xu_kg_s: -8.8065
Yv_kg_s: -65.5457
Nr_kg_m2_s: -6.7352
Xudot_kg: -0.93
Yvdot_kg: -35.5
Nrdot_kg_m2: -4.88
tau_u_max_N: 22.0
tau_r_max_Nm: 3.4
speed_min_m_s: 0.2
speed_max_m_s: 2.5
