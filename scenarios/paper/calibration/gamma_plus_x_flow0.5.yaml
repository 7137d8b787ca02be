# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_plus_x_flow0.5.meta.json
gamma: [0.4271018469954664, 1.5928061328333205, -0.6147770972669047, 1.548944956342363, 0.05653929321881933, -0.021265354691238077, 0.21713335346174192, 0.03087968911298614, 0.006363667644157105, 0.008857028898766542]
