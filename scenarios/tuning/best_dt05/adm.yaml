# best gains of point_gains_dt05.tune.yaml, trial 96 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 85752.09767215415
Kp: 16.075770373067
Kv: 11.397680008748013
Md[3]: 7686.672763415341
beta: 18590.205131801944
