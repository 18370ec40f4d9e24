# Nominal model of remus100-prestero-2001 for the laws: eq. (2) identified from the plant by manoeuvres
# (auv-identify remus100-prestero-2001 --name remus100-prestero-2001-identified --gains gains-remus100-prestero-2001 --out autopilot/model/vehicles/remus100-prestero-2001-identified.yaml; plant file sim/vehicles/remus100-prestero-2001.yaml, SHA-256 b0a9f30173c0e0e7...).
# Fitted about 1.282 m/s by output-error least squares: surge on the speed steps within 0.6 .. 1.4 x that speed and the full-rudder turning circle,
# sway and yaw on the full-rudder turning circle at that speed; the other manoeuvres validate (identification.manoeuvres:
# rms and max errors of the whole model replayed with each record's inputs, and the IMO figures of truth and model).
# The records fix only each equation's inertia times its terms (identification.fitted); the inertias the data cannot
# fix are the plant file's (identification.assumed). a12, a13, a23 are given: they do not follow from the inertias here.
# The fit keeps M2 a13 >= -0.6 (the laws divide by M3 (M2 a13 u + ud)): M2 a13 = -0.6.
# Full-rudder steady turn at 1.282 m/s: model 6.288 m, truth 6.043 m.
# speed_min 0.157 m/s: the steady speed of the lowest speed step (10 % of the range; below it the records hold no data);
# speed_max 1.332 m/s: the steady speed at 85 % of the shaft limit (top speed 1.568 m/s), so that the propeller keeps 38 % of thrust over the drag above any planned speed;
# cruise 1.282 m/s: the fit speed (guidance cruises at it by default).
# turn_radius_min 8.2 m: the truth's steady radius at 66.7 % of the rudder (9.07 deg) at the fit speed, 6.935 m, / 0.85 (the planner's spline rounds its arcs
# down to about 0.85 of the floor): the reference's tightest turn leaves a third of the rudder to the laws.
name: remus100-prestero-2001-identified
description: nominal of remus100-prestero-2001 identified by auv-identify about 1.282 m/s
source: auv-identify remus100-prestero-2001
m_kg: 30.48
Iz_kg_m2: 3.45
Xu_kg_s: -0.00919604
Yv_kg_s: -123.105
Nr_kg_m2_s: -3.89221
Xudot_kg: -0.93
Yvdot_kg: -35.5
Nrdot_kg_m2: -4.88
a12_kg: 15.8865
a13_kg: -39.588
a23_kg: 75.2372
tau_u_max_N: null
tau_r_max_Nm: null
speed_min_m_s: 0.157
speed_max_m_s: 1.332
cruise_speed_m_s: 1.282
turn_radius_min_m: 8.2
gains: gains-remus100-prestero-2001
# actuators: rudder limit and shaft limit measured (full commands held); the rudder's moment N_delta u^2 delta (positive
# angle turns to starboard: the wire's sign) and the thrust map Kn n^2 + Ku n u fitted with the rest; the lags are first-order
# fits of the actual rudder and shaft to their commands (the allocation ignores them). Authority at the rudder limit: 0.381 N m at 0.5 m/s, 1.52 N m at 1 m/s, 3.43 N m at 1.5 m/s.
actuators:
  rudder_max_deg: 13.6
  rudder_N_delta_kg_rad: 6.42211
  rudder_time_constant_s: 0.420074
  shaft_speed_max_rpm: 1525.0
  reverse_allowed: false
  thrust_Kn_N_s2: 0.016383
  thrust_Ku_N_s2_m: -0.265215
  thrust_deduction: 0.0
  wake_fraction: 0.0
  shaft_time_constant_s: 1.0
# How it was made (not used by the laws):
identification:
  tool: auv-identify
  command: auv-identify remus100-prestero-2001 --name remus100-prestero-2001-identified --gains gains-remus100-prestero-2001
    --out autopilot/model/vehicles/remus100-prestero-2001-identified.yaml
  plant: remus100-prestero-2001
  plant_file: sim/vehicles/remus100-prestero-2001.yaml
  plant_sha256: b0a9f30173c0e0e7c13d544928d3cd84634d18655b004058bc1f964279fc3acb
  speed_m_s: 1.282
  method: output-error least squares (scipy.optimize.least_squares, trust region) of eq. (2) and the
    nominal actuator map on the recorded inputs; surge with the recorded sway and yaw rate, sway-yaw
    with the recorded surge speed; start values by equation error
  assumed:
    M2: '1/65.98 kg: the plant file''s sway inertia (m - Y_vdot). The sway equation has no input, so
      the records fix only M2 Yv and M2 a13; the laws use only those products, so M2''s value changes
      no command.'
    m_kg, Iz_kg_m2: the plant file's (weighed, not identified); with a12, a13, a23 given, only the inertias
      1/M1, 1/M2, 1/M3 enter the laws.
    M1, M3: '1/31.41 kg and 1/8.33 kg m^2: the plant file''s surge and yaw inertias. With a propeller
      and a rudder as inputs the records fix M1 times each surge term and M3 times each yaw term (thrust
      map and rudder moment included), not the inertias themselves; the gauge changes no command.'
    thrust map: 'thrust_deduction 0, wake_fraction 0: the records fix (1 - t) Kn and (1 - t)(1 - w)
      Ku only, written as Kn and Ku.'
  fitted: {M1 Xu: -0.000292774, M1 a23: 2.39532, M1 Kn: 0.000521586, M1 Ku: -0.00844366, M2 Yv: -1.86579, M2 a13: -0.6, M3 Nr: -0.467252, M3 a12: 1.90714, M3 Nd: 0.770962}
  residual_units: {u_m_s: m/s, v_m_s: m/s, r_deg_s: deg/s, psi_deg: deg, pos_m: m}
  manoeuvres:
  - {name: speed step 0 -> 0.1, fit: validation, duration_s: 282.7, rms: {u_m_s: 0.00930423, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 1.45119}, max: {u_m_s: 0.0193113, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 1.7569}}
  - {name: speed step 0.1 -> 0.2, fit: validation, duration_s: 138.2, rms: {u_m_s: 0.00394515, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.273959}, max: {u_m_s: 0.00841142, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.336158}}
  - {name: speed step 0.2 -> 0.3, fit: validation, duration_s: 93.1, rms: {u_m_s: 0.00248979, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.104062}, max: {u_m_s: 0.00529792, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.132337}}
  - {name: speed step 0.3 -> 0.4, fit: validation, duration_s: 71.1, rms: {u_m_s: 0.00184247, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0526709}, max: {u_m_s: 0.00385435, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0697047}}
  - {name: speed step 0.4 -> 0.5, fit: validation, duration_s: 58.0, rms: {u_m_s: 0.00148145, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0317156}, max: {u_m_s: 0.00303993, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0433432}}
  - {name: speed step 0.5 -> 0.6, fit: [surge], duration_s: 49.4, rms: {u_m_s: 0.00124845, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0216563}, max: {u_m_s: 0.00253249, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0301667}}
  - {name: speed step 0.6 -> 0.7, fit: [surge], duration_s: 43.3, rms: {u_m_s: 0.00108312, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.016351}, max: {u_m_s: 0.00219926, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0228555}}
  - {name: speed step 0.7 -> 0.8, fit: [surge], duration_s: 38.8, rms: {u_m_s: 0.000959555, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0134206}, max: {u_m_s: 0.00197553, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0185435}}
  - {name: speed step 0.8 -> 0.9, fit: [surge], duration_s: 35.3, rms: {u_m_s: 0.00086703, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.01183}, max: {u_m_s: 0.00182584, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0159364}}
  - {name: speed step 0.9 -> 1, fit: [surge], duration_s: 32.6, rms: {u_m_s: 0.000801203, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.011051}, max: {u_m_s: 0.00172916, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0143971}}
  - {name: speed step 1 -> 0.8, fit: [surge], duration_s: 42.0, rms: {u_m_s: 0.00141592, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0192115}, max: {u_m_s: 0.00342579, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0271653}}
  - {name: speed step 0.8 -> 0.6, fit: [surge], duration_s: 53.3, rms: {u_m_s: 0.00222428, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0450733}, max: {u_m_s: 0.00538837, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0592073}}
  - {name: speed step 0.6 -> 0.4, fit: validation, duration_s: 75.8, rms: {u_m_s: 0.00388937, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.13237}, max: {u_m_s: 0.00933621, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.162461}}
  - {name: speed step 0.4 -> 0.2, fit: validation, duration_s: 141.4, rms: {u_m_s: 0.00873886, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.634439}, max: {u_m_s: 0.0202856, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.750144}}
  - {name: turn 13.6 deg @ 1.28 m/s, fit: [surge, sway-yaw], duration_s: 61.1, rms: {u_m_s: 0.00319559, v_m_s: 0.00222978, r_deg_s: 0.140054, psi_deg: 0.432891, pos_m: 0.0894968}, max: {u_m_s: 0.00911978, v_m_s: 0.0153399, r_deg_s: 0.857529, psi_deg: 1.10181, pos_m: 0.138437}, truth: {advance_m: 7.32229, transfer_m: 5.78313, tactical_diameter_m: 12.074, steady_radius_m: 6.04328}, model: {advance_m: 7.51319, transfer_m: 5.8588, tactical_diameter_m: 12.1668, steady_radius_m: 6.0375}}
  - {name: turn 9.07 deg @ 1.28 m/s, fit: validation, duration_s: 67.2, rms: {u_m_s: 0.0406576, v_m_s: 0.00991361, r_deg_s: 1.91588, psi_deg: 62.6889, pos_m: 8.14053}, max: {u_m_s: 0.0481166, v_m_s: 0.0136991, r_deg_s: 2.55666, psi_deg: 117.597, pos_m: 11.9097}, truth: {advance_m: 8.31019, transfer_m: 6.63042, tactical_diameter_m: 13.8649, steady_radius_m: 6.93466}, model: {advance_m: 10.6687, transfer_m: 9.0025, tactical_diameter_m: 18.5049, steady_radius_m: 9.2187}}
  - {name: turn 4.53 deg @ 1.28 m/s, fit: validation, duration_s: 78.2, rms: {u_m_s: 0.0620084, v_m_s: 0.0227488, r_deg_s: 3.85812, psi_deg: 149.894, pos_m: 24.0524}, max: {u_m_s: 0.0715172, v_m_s: 0.0265035, r_deg_s: 4.54364, psi_deg: 279.561, pos_m: 37.3884}, truth: {advance_m: 10.2197, transfer_m: 8.2817, tactical_diameter_m: 17.0321, steady_radius_m: 8.50528}, model: {advance_m: 20.1286, transfer_m: 18.4023, tactical_diameter_m: 37.4947, steady_radius_m: 18.7385}}
  - {name: turn 13.6 deg @ 0.641 m/s, fit: validation, duration_s: 111.9, rms: {u_m_s: 0.0326878, v_m_s: 0.0148049, r_deg_s: 0.119166, psi_deg: 4.34197, pos_m: 0.706231}, max: {u_m_s: 0.0375362, v_m_s: 0.0175626, r_deg_s: 0.424491, psi_deg: 9.2147, pos_m: 1.39682}, truth: {advance_m: 7.18531, transfer_m: 5.73293, tactical_diameter_m: 12.0677, steady_radius_m: 6.04328}, model: {advance_m: 7.38192, transfer_m: 6.04786, tactical_diameter_m: 12.4969, steady_radius_m: 6.28845}}
  - {name: zigzag 10/10 @ 1.28 m/s, fit: validation, duration_s: 38.5, rms: {u_m_s: 0.00647297, v_m_s: 0.0127915, r_deg_s: 3.18646, psi_deg: 6.49101, pos_m: 1.33888}, max: {u_m_s: 0.0169279, v_m_s: 0.0328585, r_deg_s: 7.81267, psi_deg: 12.6247, pos_m: 2.92254}, truth: {overshoot1_deg: 8.4584, overshoot2_deg: 9.0189}, model: {overshoot1_deg: 4.56956, overshoot2_deg: 4.33346}}
  - {name: zigzag 13.6/20 @ 1.28 m/s, fit: validation, duration_s: 45.5, rms: {u_m_s: 0.0130022, v_m_s: 0.00807759, r_deg_s: 2.57214, psi_deg: 6.60104, pos_m: 1.71369}, max: {u_m_s: 0.0238982, v_m_s: 0.0251502, r_deg_s: 8.03753, psi_deg: 11.7766, pos_m: 3.56147}, truth: {overshoot1_deg: 10.8854, overshoot2_deg: 9.59645}, model: {overshoot1_deg: 6.97557, overshoot2_deg: 5.62954}}
