# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# poses: 8
# fit residual RMS: force 0.0775541 N, torque 0.000666149 N.m
# regressor condition (g0-normalised): 3.09499
# cosim calibrate: 8 poses, hold 4.0 s (mean over the last 2.0 s), current 0.5 m/s; scenario gamma_minus_z_flow0.5_scenario.yaml
gamma: [0.4242708935976723, 0.828882924948483, -0.6212430143670055, 0.43048771777975786, 0.05712279716958808, -0.021036646590791866, 0.2164738070125081, 0.0286397117287001, -0.02545315891818723, 0.010421779580830598]
# under-flow calibration for force_estimation.yaml (minus_z): poses turn the sensor about the flow axis y_B; made by flow_calibrations.py minus_z 0.5
