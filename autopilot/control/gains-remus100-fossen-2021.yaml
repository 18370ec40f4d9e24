# Gains of the laws for the REMUS 100 on Fossen's model: the nominal
# autopilot/model/vehicles/remus100-fossen-2021.yaml (identified from the truth by
# auv-identify) flying the truth sim/vehicles/remus100-fossen-2021.yaml. The vehicle file
# names this file, so auv-experiment / auv-autopilot / auv-run --vehicle remus100-fossen-2021
# fly with it unless --gains is given.
#
# How they were derived (no tuning on flights): the gains of
# gains-remus100-prestero-2001.yaml were chosen by rules stated in that file, each tied to a
# property of the vehicle; every rule was evaluated again with Fossen's numbers, and where
# the rule admits the Prestero value it is kept:
# - kinematics k = 0.25 1/s, l = 0.5 m/s (eq. (9)). Rule: the position loop well below the
#   yaw loop the rudder can give at the lowest planned leg speeds, ud below the top speed,
#   and the yaw-law divisor M2 a13 u + ud > 0 for ud >= u_ref - l. Fossen: rudder authority
#   (truth, 15 deg) 0.22 / 0.71 / 1.61 N m at 0.56 / 1.0 / 1.5 m/s against Prestero's 0.46 /
#   1.46 / 3.29 N m, on a similar yaw inertia (7.45 against 8.33 kg m^2), so the same or a
#   slower position loop: 0.25 is kept (the guidance's smallest turn, 31.2 m against 8.2 m,
#   asks far less yaw rate of it: 0.048 rad/s at 1.5 m/s against 0.16 rad/s at 1.28 m/s).
#   Cruise 1.5 + l = 2.0 m/s is below the top speed 2.55 m/s and the nominal's speed_max
#   2.17 m/s; the divisor with the nominal's M2 a13 = -0.6 at cruise: -0.6 * 1.5 + 1.0 =
#   0.10 m/s > the 0.02 m/s floor.
# - guards.singular_floor 0.01. Rule: cap |x|^(q/p - 1) so the rudder does not chatter
#   behind its lag; the same rudder lag (0.1 s servo, 30 deg/s rate limit) as Prestero's: kept.
# - W and phi. Rule: W1 about what the propeller can add at cruise (0.3-1 N, 0.01-0.03
#   m/s^2) and boundary-layer bandwidths W/phi below the shaft's (1 s) and the rudder's lags.
#   Fossen's propeller adds far more at cruise (1.66 m/s^2 at full shaft at 1.5 m/s, against
#   Prestero's 0.057 m/s^2 at 1.28 m/s), so W1 0.01-0.03 is well inside it; the lags are the
#   same: the bandwidths, and so W and phi, are kept.
# - TSMC beta2 1.0, FTSMC alpha2 1.0, NTSMC c1 5.0, c2 1.0: chosen against oscillation of the
#   sway error with the position loop and against surge saturation of NTSMC's k1 |eu|^(1/3)
#   term; both depend on the kinematic gains and the actuator lags, which are the same: kept.
# So the numbers are Prestero's. How they fly Fossen (every shipped mission, offline and in
# the lockstep SITL): docs/realism.md. Current compensation off, as the paper's laws.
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
