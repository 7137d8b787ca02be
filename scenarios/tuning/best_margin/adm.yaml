# best gains of point_gains_margin.tune.yaml, trial 56 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 383459.45027906133
Kp: 61.25715067656208
Kv: 23.15229156202566
