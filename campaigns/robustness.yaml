# Robustness of the four laws (docs/campaigns.md): TSMC, FTSMC, NTSMC and SMC on both REMUS
# 100 truth models, each flown by its own identified nominal model and gains file (the
# vehicle names both; the plant is the truth model of the vehicle's name), on the square and
# the survey, with the current compensation off and on: 2 x 2 x 4 x 2 = 32 conditions, each
# on the same 63 draws (common random numbers: a paired comparison), 2016 runs. Every draw:
# every hydrodynamic coefficient of the truth within +-25 % (Enayati, Sarhadi et al. 2016),
# a current of 0-0.5 m/s from any direction, and its own sensor noise; the laws fly on the
# navigation EKF fed by the typical sensor suite (0.5 m fixes every second, DVL 0.01 m/s,
# heading 0.5 deg with a 1 deg bias, yaw rate 0.1 deg/s).
#   auv-campaign run campaigns/robustness.yaml --out out/robustness
#   auv-campaign report out/robustness
name: robustness
seed: 20261222
description: four laws on both REMUS 100 truth models with their own nominals and gains,
  +-25 % hydrodynamic coefficients, currents 0-0.5 m/s from any direction with compensation
  off and on, the typical sensors and the navigation EKF, square and survey
base:
  navigation: ekf
  position_sigma: 0.5      # m, each axis
  fix_period: 1.0          # s between position fixes
  velocity_sigma: 0.01     # m/s, DVL
  heading_sigma: 0.5       # deg
  heading_bias: 1.0        # deg
  yaw_rate_sigma: 0.1      # deg/s
sweep:
  vehicle: [remus100-prestero-2001, remus100-fossen-2021]
  mission: [square, survey]
  scheme: [tsmc, ftsmc, ntsmc, smc]
  current_compensation: ["off", "on"]
random:
  current: {speed: {uniform: [0.0, 0.5]}, direction: {uniform: [0, 360]}}
  plant_scale: {relative_uniform: 0.25}   # every hydrodynamic coefficient of the truth
samples: 63
common_random_numbers: true
