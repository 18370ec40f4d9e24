# Nominal model of remus100-fossen-2021 for the laws: eq. (2) identified from the plant by manoeuvres
# (auv-identify remus100-fossen-2021 --name remus100-fossen-2021 --gains gains-remus100-fossen-2021 --out autopilot/model/vehicles/remus100-fossen-2021.yaml; plant file sim/vehicles/remus100-fossen-2021.yaml, SHA-256 e5826d67dc182428...).
# Fitted about 1.5 m/s by output-error least squares: surge on the speed steps within 0.6 .. 1.4 x that speed and the full-rudder turning circle,
# sway and yaw on the full-rudder turning circle at that speed; the other manoeuvres validate (identification.manoeuvres:
# rms and max errors of the whole model replayed with each record's inputs, and the IMO figures of truth and model).
# The records fix only each equation's inertia times its terms (identification.fitted); the inertias the data cannot
# fix are the plant file's (identification.assumed). a12, a13, a23 are given: they do not follow from the inertias here.
# The fit keeps M2 a13 >= -0.6 (the laws divide by M3 (M2 a13 u + ud)): M2 a13 = -0.6.
# Full-rudder steady turn at 1.5 m/s: model 19.38 m, truth 19.59 m.
# speed_min 0.222 m/s: the steady speed of the lowest speed step (10 % of the range; below it the records hold no data);
# speed_max 2.17 m/s: the steady speed at 85 % of the shaft limit (top speed 2.554 m/s), so that the propeller keeps 38 % of thrust over the drag above any planned speed;
# cruise 1.5 m/s: the fit speed (guidance cruises at it by default).
# turn_radius_min 31.2 m: the truth's steady radius at 66.7 % of the rudder (10 deg) at the fit speed, 26.47 m, / 0.85 (the planner's spline rounds its arcs
# down to about 0.85 of the floor): the reference's tightest turn leaves a third of the rudder to the laws.
name: remus100-fossen-2021
description: nominal of remus100-fossen-2021 identified by auv-identify about 1.5 m/s
source: auv-identify remus100-fossen-2021
m_kg: 31.0294
Iz_kg_m2: 4.02777
Xu_kg_s: -0.141688
Yv_kg_s: -24.1372
Nr_kg_m2_s: -21.8688
Xudot_kg: -0.838909
Yvdot_kg: -29.4376
Nrdot_kg_m2: -3.42621
a12_kg: 3.3182
a13_kg: -36.2802
a23_kg: 78.2905
tau_u_max_N: null
tau_r_max_Nm: null
speed_min_m_s: 0.222
speed_max_m_s: 2.17
cruise_speed_m_s: 1.5
turn_radius_min_m: 31.2
gains: gains-remus100-fossen-2021
# actuators: rudder limit and shaft limit measured (full commands held); the rudder's moment N_delta u^2 delta (positive
# angle turns to starboard: the wire's sign) and the thrust map Kn n^2 + Ku n u fitted with the rest; the lags are first-order
# fits of the actual rudder and shaft to their commands (the allocation ignores them). Authority at the rudder limit: 0.285 N m at 0.5 m/s, 1.14 N m at 1 m/s, 2.56 N m at 1.5 m/s.
actuators:
  rudder_max_deg: 15.0
  rudder_N_delta_kg_rad: 4.34867
  rudder_time_constant_s: 0.450953
  shaft_speed_max_rpm: 1525.0
  reverse_allowed: false
  thrust_Kn_N_s2: 0.226601
  thrust_Ku_N_s2_m: -2.24813
  thrust_deduction: 0.0
  wake_fraction: 0.0
  shaft_time_constant_s: 1.0
# How it was made (not used by the laws):
identification:
  tool: auv-identify
  command: auv-identify remus100-fossen-2021 --name remus100-fossen-2021 --gains gains-remus100-fossen-2021
    --out autopilot/model/vehicles/remus100-fossen-2021.yaml
  plant: remus100-fossen-2021
  plant_file: sim/vehicles/remus100-fossen-2021.yaml
  plant_sha256: e5826d67dc1824282ce9d461f838b5a3f5d4d4065663038e89e8e0823bc360c3
  speed_m_s: 1.5
  method: output-error least squares (scipy.optimize.least_squares, trust region) of eq. (2) and the
    nominal actuator map on the recorded inputs; surge with the recorded sway and yaw rate, sway-yaw
    with the recorded surge speed; start values by equation error
  assumed:
    M2: '1/60.467 kg: the plant file''s sway inertia (m - Y_vdot). The sway equation has no input, so
      the records fix only M2 Yv and M2 a13; the laws use only those products, so M2''s value changes
      no command.'
    m_kg, Iz_kg_m2: the plant file's (weighed, not identified); with a12, a13, a23 given, only the inertias
      1/M1, 1/M2, 1/M3 enter the laws.
    M1, M3: '1/31.8683 kg and 1/7.45398 kg m^2: the plant file''s surge and yaw inertias. With a propeller
      and a rudder as inputs the records fix M1 times each surge term and M3 times each yaw term (thrust
      map and rudder moment included), not the inertias themselves; the gauge changes no command.'
    thrust map: 'thrust_deduction 0, wake_fraction 0: the records fix (1 - t) Kn and (1 - t)(1 - w)
      Ku only, written as Kn and Ku.'
  fitted: {M1 Xu: -0.00444605, M1 a23: 2.45669, M1 Kn: 0.00711053, M1 Ku: -0.0705443, M2 Yv: -0.399179, M2 a13: -0.6, M3 Nr: -2.93384, M3 a12: 0.445158, M3 Nd: 0.583403}
  residual_units: {u_m_s: m/s, v_m_s: m/s, r_deg_s: deg/s, psi_deg: deg, pos_m: m}
  manoeuvres:
  - {name: speed step 0 -> 0.1, fit: validation, duration_s: 51.4, rms: {u_m_s: 0.0285347, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.821078}, max: {u_m_s: 0.0335322, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 1.43387}}
  - {name: speed step 0.1 -> 0.2, fit: validation, duration_s: 30.1, rms: {u_m_s: 0.014324, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.255362}, max: {u_m_s: 0.0229025, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.412714}}
  - {name: speed step 0.2 -> 0.3, fit: validation, duration_s: 22.9, rms: {u_m_s: 0.00568219, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0772254}, max: {u_m_s: 0.0111892, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.117069}}
  - {name: speed step 0.3 -> 0.4, fit: validation, duration_s: 20.0, rms: {u_m_s: 0.0020921, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0219723}, max: {u_m_s: 0.00540424, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0276083}}
  - {name: speed step 0.4 -> 0.5, fit: [surge], duration_s: 20.0, rms: {u_m_s: 0.00101876, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00478482}, max: {u_m_s: 0.00274338, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00770919}}
  - {name: speed step 0.5 -> 0.6, fit: [surge], duration_s: 20.0, rms: {u_m_s: 0.000739061, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00294398}, max: {u_m_s: 0.00165692, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00602753}}
  - {name: speed step 0.6 -> 0.7, fit: [surge], duration_s: 20.0, rms: {u_m_s: 0.000452189, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00194076}, max: {u_m_s: 0.00138525, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0031833}}
  - {name: speed step 0.7 -> 0.8, fit: [surge], duration_s: 20.0, rms: {u_m_s: 0.000611448, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00688589}, max: {u_m_s: 0.00155187, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0104823}}
  - {name: speed step 0.8 -> 0.9, fit: validation, duration_s: 20.0, rms: {u_m_s: 0.00121963, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.01419}, max: {u_m_s: 0.00196651, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0238444}}
  - {name: speed step 0.9 -> 1, fit: validation, duration_s: 20.0, rms: {u_m_s: 0.00194174, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0223684}, max: {u_m_s: 0.00252474, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0384663}}
  - {name: speed step 1 -> 0.8, fit: validation, duration_s: 20.0, rms: {u_m_s: 0.0005209, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00564502}, max: {u_m_s: 0.00147193, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00900823}}
  - {name: speed step 0.8 -> 0.6, fit: [surge], duration_s: 20.0, rms: {u_m_s: 0.000696074, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.005218}, max: {u_m_s: 0.00106069, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0103109}}
  - {name: speed step 0.6 -> 0.4, fit: [surge], duration_s: 20.4, rms: {u_m_s: 0.000902897, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.00844999}, max: {u_m_s: 0.00280631, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.0117699}}
  - {name: speed step 0.4 -> 0.2, fit: validation, duration_s: 30.6, rms: {u_m_s: 0.0112851, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.194338}, max: {u_m_s: 0.0148747, v_m_s: 0.0, r_deg_s: 0.0, psi_deg: 0.0, pos_m: 0.338565}}
  - {name: turn 15 deg @ 1.5 m/s, fit: [surge, sway-yaw], duration_s: 134.6, rms: {u_m_s: 0.000947019, v_m_s: 0.00378938, r_deg_s: 0.0504237, psi_deg: 0.384406, pos_m: 0.306367}, max: {u_m_s: 0.00747866, v_m_s: 0.0296306, r_deg_s: 0.537009, psi_deg: 0.752065, pos_m: 0.463421}, truth: {advance_m: 21.3985, transfer_m: 17.4315, tactical_diameter_m: 39.0874, steady_radius_m: 19.5901}, model: {advance_m: 21.4567, transfer_m: 17.6295, tactical_diameter_m: 39.2245, steady_radius_m: 19.6282}}
  - {name: turn 10 deg @ 1.5 m/s, fit: validation, duration_s: 177.1, rms: {u_m_s: 0.00214686, v_m_s: 0.0277773, r_deg_s: 0.298828, psi_deg: 28.3904, pos_m: 13.1601}, max: {u_m_s: 0.00366926, v_m_s: 0.0382216, r_deg_s: 0.703288, psi_deg: 50.7703, pos_m: 22.0573}, truth: {advance_m: 28.4272, transfer_m: 24.0073, tactical_diameter_m: 52.8656, steady_radius_m: 26.4749}, model: {advance_m: 31.1299, transfer_m: 27.1946, tactical_diameter_m: 58.4566, steady_radius_m: 29.2368}}
  - {name: turn 5 deg @ 1.5 m/s, fit: validation, duration_s: 292.4, rms: {u_m_s: 0.00197328, v_m_s: 0.0487483, r_deg_s: 0.430602, psi_deg: 70.0083, pos_m: 56.3213}, max: {u_m_s: 0.00201683, v_m_s: 0.0499836, r_deg_s: 0.767532, psi_deg: 123.305, pos_m: 78.332}, truth: {advance_m: 47.3699, transfer_m: 41.801, tactical_diameter_m: 89.8318, steady_radius_m: 44.9474}, model: {advance_m: 60.1635, transfer_m: 56.0257, tactical_diameter_m: 116.427, steady_radius_m: 58.2181}}
  - {name: turn 15 deg @ 0.75 m/s, fit: validation, duration_s: 335.1, rms: {u_m_s: 0.0129383, v_m_s: 0.0462426, r_deg_s: 0.175683, psi_deg: 32.5502, pos_m: 13.8958}, max: {u_m_s: 0.013188, v_m_s: 0.0472501, r_deg_s: 0.619827, psi_deg: 56.6461, pos_m: 22.3438}, truth: {advance_m: 27.7773, transfer_m: 23.0162, tactical_diameter_m: 51.1097, steady_radius_m: 25.598}, model: {advance_m: 30.4608, transfer_m: 27.9737, tactical_diameter_m: 58.0594, steady_radius_m: 29.0213}}
  - {name: turn 15 deg @ 2.17 m/s, fit: validation, duration_s: 88.3, rms: {u_m_s: 0.0190877, v_m_s: 0.106238, r_deg_s: 0.36454, psi_deg: 9.75211, pos_m: 3.85394}, max: {u_m_s: 0.0219938, v_m_s: 0.115193, r_deg_s: 1.63459, psi_deg: 19.9995, pos_m: 6.67274}, truth: {advance_m: 19.5797, transfer_m: 15.8052, tactical_diameter_m: 35.4811, steady_radius_m: 17.7822}, model: {advance_m: 20.1341, transfer_m: 15.6619, tactical_diameter_m: 37.0229, steady_radius_m: 18.6173}}
  - {name: zigzag 10/10 @ 1.5 m/s, fit: validation, duration_s: 43.8, rms: {u_m_s: 0.00388219, v_m_s: 0.025473, r_deg_s: 0.876008, psi_deg: 1.27619, pos_m: 0.191731}, max: {u_m_s: 0.00846953, v_m_s: 0.0386502, r_deg_s: 2.10078, psi_deg: 3.1143, pos_m: 0.432753}, truth: {overshoot1_deg: 1.55004, overshoot2_deg: 1.38681}, model: {overshoot1_deg: 1.22886, overshoot2_deg: 0.888025}}
  - {name: zigzag 15/20 @ 1.5 m/s, fit: validation, duration_s: 59.6, rms: {u_m_s: 0.00675082, v_m_s: 0.0117363, r_deg_s: 0.844527, psi_deg: 1.25828, pos_m: 0.391026}, max: {u_m_s: 0.0174252, v_m_s: 0.0296306, r_deg_s: 2.9288, psi_deg: 2.66965, pos_m: 0.772121}, truth: {overshoot1_deg: 2.571, overshoot2_deg: 2.5469}, model: {overshoot1_deg: 1.3259, overshoot2_deg: 1.37243}}
