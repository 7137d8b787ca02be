# best gains of point_gains_collocated.tune.yaml, trial 92 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 182430.1104238124
Kp: 33.390618233286055
Kv: 24.962457991258145
Md[3]: 7051.808243309509
beta: 7268.15327750923
