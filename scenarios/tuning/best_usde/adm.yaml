# best gains of point_gains_usde.tune.yaml, trial 63 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 761867.7628806805
Kp: 96.74246301846972
Kv: 17.695650608662092
