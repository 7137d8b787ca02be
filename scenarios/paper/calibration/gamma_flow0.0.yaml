# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py
# gamma = [m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), mu_off_S (N.m, 3)]
# how it was made, residuals and condition: gamma_flow0.0.meta.json
gamma: [0.42797826590123234, 0.8377934316841373, -0.6175507318205495, 1.565420950456238, 0.057317957233924285, -0.020432484976436148, 0.21654808285446353, 0.031192200113452258, -0.02116578288631152, 0.010449674202348751]
