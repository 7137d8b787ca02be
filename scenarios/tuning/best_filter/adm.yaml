# best gains of point_gains_filter.tune.yaml, trial 52 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 262994.96331498586
Kp: 66.98062201493659
Kv: 13.359056714054434
Md[3]: 8356.912504844031
tau_f: 0.033760471147736275
