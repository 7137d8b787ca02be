# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_plus_x_flow0.5.meta.json
gamma: [0.4274988866807572, 1.5968841299017673, -0.608718851572734, 1.552689226646759, 0.05650777007566612, -0.02165405298751321, 0.21734374765776263, 0.031006777755351867, 0.006478763306509914, 0.008959663163051967]
