# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# poses: 8
# fit residual RMS: force 0.244049 N, torque 0.00105152 N.m
# regressor condition (g0-normalised): 3.09483
# cosim calibrate: 8 poses, hold 4.0 s (mean over the last 2.0 s), current 1.0 m/s; scenario gamma_minus_z_flow1.0_scenario.yaml
gamma: [0.42447987338871485, 0.8281257140005194, -0.6193468455943136, -2.9131256997747124, 0.05711670126027723, -0.021019758516923257, 0.21608604581012222, 0.022020690076449707, -0.03901558802264807, 0.01041200326554258]
# under-flow calibration for force_estimation.yaml (minus_z): poses turn the sensor about the flow axis y_B; made by flow_calibrations.py minus_z 1.0
