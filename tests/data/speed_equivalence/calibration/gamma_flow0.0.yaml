# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_flow0.0.meta.json
gamma: [0.42818356781241595, 0.8369252223161006, -0.6215522601458533, 1.5676498238988854, 0.05721607681839177, -0.020647364084507125, 0.21646579028387675, 0.031161416446630404, -0.021126999841407538, 0.010354447865185037]
