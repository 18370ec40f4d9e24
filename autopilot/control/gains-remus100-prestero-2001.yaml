# Gains of the laws for the REMUS 100 on Prestero's model: the nominal
# autopilot/model/vehicles/remus100-prestero-2001.yaml flying the truth
# sim/vehicles/remus100-prestero-2001.yaml (rudder and propeller, allocation by
# autopilot/control/allocation.py). Same laws and equations as the paper; only the numbers
# change. Use: auv-experiment / auv-autopilot --vehicle remus100-prestero-2001 --gains THIS.
#
# Why the paper's section-5 gains cannot fly this vehicle (measured offline, every shipped
# mission, still water): the paper's gains ask for reaching accelerations of 0.5 m/s^2 in
# surge (W1/M1 = 15.7 N against the propeller's 0.45-4.4 N above the drag at cruise) and
# boundary layers phi = 0.01 whose bandwidth W/phi (15-100 rad/s) is far above the rudder's
# 0.1 s lag and the shaft's 1 s lag; the rudder then bangs between its limits (20 deg/s of
# rudder travel on the square, 40-98 % of the steps saturated in yaw), and the kinematic
# loop's l = 2 m/s asks for ground speeds the vehicle cannot reach (ud up to 3.5 m/s, the
# top speed is 1.57 m/s): on the paper's gains the square flew with 3.5 m cross-track RMS
# on its legs and 8 m tracking RMS, the line mission fell back to the fallback law for 40 %
# of the time.
#
# How these were chosen (offline grid searches over square, line and hairpin in still water
# and survey in a 0.3 m/s cross current with the compensation on; the resulting table is in
# docs/realism.md):
# - kinematics k = 0.25 1/s, l = 0.5 m/s (eq. (9)): the position loop well below the yaw
#   loop the rudder can give at the lowest planned speeds (at 0.56 m/s the rudder's
#   authority is 0.46 N m); with k = 0.5 the line mission (0.56 m/s) fell back for 7-185 s;
#   l = 0.5 m/s keeps ud below the top speed and the yaw-law divisor M2 a13 u + ud > 0
#   (ud >= u_ref - 0.5).
# - guards.singular_floor 0.01 (was 1e-3): caps TSMC/FTSMC's |x|^(q/p - 1) at 6.3 instead of
#   15.8, the gain that made the rudder chatter about ev = 0 behind its 0.1 s lag.
# - W1 0.01-0.03 m/s^2 (about 0.3-1 N of reaching force: what the propeller can add at
#   cruise), W2 0.1-0.2, phi 0.2-0.4: boundary-layer bandwidths W/phi of 0.03-0.5 rad/s in
#   surge and 0.25-1 rad/s in yaw, below the shaft's and the rudder's lags.
# - TSMC beta2 1.0 (sway surface ev' + beta2 ev^(3/5)): with 0.2 the sway error converged as
#   slowly as the position loop and the two oscillated; FTSMC alpha2 1.0 does that job there.
# - NTSMC c1 5.0: its surge law's k1 |eu|^(1/3) term (k1 = (q1/p1)/c1) is steep at small eu;
#   with c1 = 0.5 the surge command saturated on 50-60 % of the steps and, in a current, the
#   run fell back; c2 1.0 (0.3 chattered; 2-4 failed in the current).
# Current compensation (not in the paper): off here, as the paper's laws; switch it on with
# `--current-compensation on` (auv-experiment) or compensation: true. ki 0.05 1/s^2 (position
# error), kv 0.5 1/s (sway velocity error: takes up a current within seconds of the start).
kinematics:
  kx: 0.25
  ky: 0.25
  lx: 0.5
  ly: 0.5
  compensation: false
  ki: 0.05
  kv: 0.5
  current_max_m_s: 1.0
guards:
  singular_floor: 0.01
tsmc: {beta1: 0.3, beta2: 1.0, W1: 0.03, W2: 0.1, phi: 0.4}
ftsmc: {alpha1: 0.3, alpha2: 1.0, beta1: 0.3, beta2: 0.2, W1: 0.03, W2: 0.2, phi: 0.2}
ntsmc: {c1: 5.0, c2: 1.0, W1: 0.01, W2: 0.2, phi: 0.2}
# SMC (not in the paper): FTSMC's numbers without the terminal terms.
smc: {lambda1: 0.3, lambda2: 1.0, W1: 0.03, W2: 0.2, phi: 0.2}
