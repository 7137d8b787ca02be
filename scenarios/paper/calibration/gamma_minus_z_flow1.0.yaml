# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_minus_z_flow1.0.meta.json
gamma: [0.4240344153319037, 0.8369174945241908, -0.6180647803227878, -2.662736907235723, 0.05699473859776033, -0.020772741663079457, 0.2169915207131115, 0.022380274709616645, -0.037487845232406385, 0.010261765640952106]
