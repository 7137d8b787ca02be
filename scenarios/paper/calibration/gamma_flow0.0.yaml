# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# poses: 12
# fit residual RMS: force 0.0339063 N, torque 0.000604282 N.m
# regressor condition (g0-normalised): 1.82687
# cosim calibrate: 12 poses, hold 3.0 s (mean over the last 1.0 s), current 0.0 m/s; scenario gamma_flow0.0_scenario.yaml
gamma: [0.42797826590123234, 0.8377934316841373, -0.6175507318205495, 1.565420950456238, 0.057317957233924285, -0.020432484976436148, 0.21654808285446353, 0.031192200113452258, -0.02116578288631152, 0.010449674202348751]
