# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_minus_z_flow0.5.meta.json
gamma: [0.42420201427744864, 0.8358654277199784, -0.6200195327975715, 0.5049873138511952, 0.05705519620529009, -0.02099886357180926, 0.21660917273478492, 0.028818905569907925, -0.024948016506381857, 0.010409156314479969]
