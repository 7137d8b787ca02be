# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_minus_z_flow0.5.meta.json
gamma: [0.4242323049946734, 0.8344692304137196, -0.6211506704642739, 0.5031004992847882, 0.057047880788958207, -0.02104285547221183, 0.2166736509392787, 0.02876404650316225, -0.02497297203464852, 0.010378940364392485]
