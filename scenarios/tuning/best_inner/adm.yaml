# best gains of point_gains_inner.tune.yaml, trial 130 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 231470.12104366944
Kp: 40.764279089581386
Kv: 9.283172473227797
