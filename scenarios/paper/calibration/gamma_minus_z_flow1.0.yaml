# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_minus_z_flow1.0.meta.json
gamma: [0.42447987338871485, 0.8281257140005194, -0.6193468455943136, -2.9131256997747124, 0.05711670126027723, -0.021019758516923257, 0.21608604581012222, 0.022020690076449707, -0.03901558802264807, 0.01041200326554258]
