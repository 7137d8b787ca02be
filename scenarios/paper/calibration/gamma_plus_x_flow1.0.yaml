# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_plus_x_flow1.0.meta.json
gamma: [0.42780560962843084, 3.944139538726148, -0.6206878688861789, 1.5450995138080263, 0.057807745930127614, -0.020995922522667437, 0.21725918665908525, 0.03095009700471203, 0.09146706018867404, 0.004042506081796853]
