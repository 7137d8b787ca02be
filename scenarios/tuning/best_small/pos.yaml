# best gains of point_gains.small.tune.yaml, trial 3 (cosim tune, 2026-12-15, version 0.1.0)
# use as: components.pos.parameters_file: pos.yaml
T1[1]: 28.661519451182794
T1[2]: 28.661519451182794
T1[3]: 28.661519451182794
T2[1]: 87.51314037763247
T2[2]: 87.51314037763247
T2[3]: 87.51314037763247
