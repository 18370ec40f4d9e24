# REMUS, horizontal plane, exactly as printed in Table 1 of
# Elmokadem, Zribi, Youcef-Toumi (2017), Ocean Engineering.
# N_rdot = -35.5 kg m^2 repeats Y_vdot and is probably a typo (see remus100-prestero);
# it is kept here so that the paper's simulations can be reproduced.
# No actuator limits: the paper's simulations have none.
name: remus100-paper
description: REMUS 100, paper Table 1 as printed, no actuator limits
source: Elmokadem et al. 2017, Table 1
m_kg: 30.48
Iz_kg_m2: 3.45
Xu_kg_s: -8.8065
Yv_kg_s: -65.5457
Nr_kg_m2_s: -6.7352
Xudot_kg: -0.93
Yvdot_kg: -35.5
Nrdot_kg_m2: -35.5
tau_u_max_N: null
tau_r_max_Nm: null
speed_min_m_s: 0.2
speed_max_m_s: 2.5
