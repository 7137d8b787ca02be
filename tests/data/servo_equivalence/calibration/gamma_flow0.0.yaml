# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_flow0.0.meta.json
gamma: [0.4297440761426887, 0.8648890652216367, -0.6250942626437197, 1.6166705838401438, 0.05752741967424479, -0.020493390552244563, 0.2164554223736282, 0.03199578983449331, -0.021588872002651093, 0.010930182448338283]
