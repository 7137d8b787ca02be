# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_plus_x_flow1.0.meta.json
gamma: [0.4263732589857047, 3.8252019682747247, -0.5713859033121423, 1.5771906388656456, 0.056558870288398615, -0.02097539516610447, 0.21703640328091658, 0.03071341320572832, 0.08676309368614438, 0.004997121580599541]
