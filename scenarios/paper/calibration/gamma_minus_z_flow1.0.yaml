# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_minus_z_flow1.0.meta.json
gamma: [0.4240932613954519, 0.835813518951445, -0.6198793932191193, -2.6647845929020764, 0.05692195037130935, -0.02079657149306043, 0.21707265272857038, 0.02231611211338003, -0.03751538236436095, 0.010223367867730107]
