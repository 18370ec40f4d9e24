# A small campaign over today's auv-experiment options (docs/campaigns.md): three schemes x
# two missions on Prestero's REMUS 100 truth model with its gains file, each flown on
# the same 6 draws of a current, position noise and +-20 % on every hydrodynamic
# coefficient of the truth (common random numbers: a paired comparison of the schemes).
#   python -m experiments.campaign.cli run campaigns/example.yaml --out out/example
#   python -m experiments.campaign.cli report out/example
name: example
seed: 20261222
description: schemes x missions on remus100-prestero-2001 in a random current, with noisy
  position fixes and perturbed hydrodynamic coefficients
base:
  vehicle: remus100-prestero-2001
  plant: remus100-prestero-2001
  gains: autopilot/control/gains-remus100-prestero-2001.yaml
  duration: 220            # s: the square's last waypoint is planned at 192 s
sweep:
  mission: [line, square]
  scheme: [tsmc, ftsmc, ntsmc]
random:
  current: {speed: {uniform: [0.0, 0.3]}, direction: {uniform: [0, 360]}}
  position_sigma: {uniform: [0.0, 0.5]}
  plant_scale: {relative_uniform: 0.2}
samples: 6
common_random_numbers: true
