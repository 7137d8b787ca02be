# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_minus_z_flow0.5.meta.json
gamma: [0.4242708935976723, 0.828882924948483, -0.6212430143670055, 0.43048771777975786, 0.05712279716958808, -0.021036646590791866, 0.2164738070125081, 0.0286397117287001, -0.02545315891818723, 0.010421779580830598]
