# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_plus_x_flow0.5.meta.json
gamma: [0.4275804908262284, 1.6174855714315868, -0.6189790389298974, 1.5448797452795615, 0.05703849835485765, -0.02102784332288022, 0.21723432915386187, 0.0309065377861565, 0.0073542322094745675, 0.008774923406163824]
