"""REMUS AUV autopilot: vehicle model, terminal sliding-mode laws, guidance and the
MAVLink vehicle process.

Subpackages
-----------
model     vehicle parameters and the equations of motion (paper eqs. 1-2)
control   desired velocities and the TSMC, FTSMC, NTSMC and SMC laws (pure functions)
guidance  references: the paper's analytic trajectories and mission references
"""
