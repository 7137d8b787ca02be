# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# poses: 8
# fit residual RMS: force 0.149527 N, torque 0.00591159 N.m
# regressor condition (g0-normalised): 3.09492
# cosim calibrate: 8 poses, hold 4.0 s (mean over the last 2.0 s), current 1.0 m/s; scenario gamma_plus_x_flow1.0_scenario.yaml
gamma: [0.42780560962843084, 3.944139538726148, -0.6206878688861789, 1.5450995138080263, 0.057807745930127614, -0.020995922522667437, 0.21725918665908525, 0.03095009700471203, 0.09146706018867404, 0.004042506081796853]
# under-flow calibration for force_estimation.yaml (plus_x): poses turn the sensor about the flow axis y_B; made by flow_calibrations.py plus_x 1.0
