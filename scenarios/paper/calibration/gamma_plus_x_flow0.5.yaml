# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# poses: 8
# fit residual RMS: force 0.0409817 N, torque 0.00175231 N.m
# regressor condition (g0-normalised): 3.09487
# cosim calibrate: 8 poses, hold 4.0 s (mean over the last 2.0 s), current 0.5 m/s; scenario gamma_plus_x_flow0.5_scenario.yaml
gamma: [0.4275804908262284, 1.6174855714315868, -0.6189790389298974, 1.5448797452795615, 0.05703849835485765, -0.02102784332288022, 0.21723432915386187, 0.0309065377861565, 0.0073542322094745675, 0.008774923406163824]
# under-flow calibration for force_estimation.yaml (plus_x): poses turn the sensor about the flow axis y_B; made by flow_calibrations.py plus_x 0.5
