# best gains of point_gains.small.tune.yaml, trial 2 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 595219.8736087829
Kp: 31.67756742582621
Kv: 0.8724141110215591
Md[3]: 5423.107677993377
beta: 25273.49187488286
