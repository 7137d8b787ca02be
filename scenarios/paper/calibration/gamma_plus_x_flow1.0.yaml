# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_plus_x_flow1.0.meta.json
gamma: [0.4268417316512191, 3.801890677149084, -0.6234644819527444, 1.553326684572418, 0.056607198215290054, -0.021959797905488937, 0.21711642201169773, 0.031231003497387517, 0.08607088987998715, 0.0044296413761513755]
