# best gains of point_path_gains.tune.yaml, trial 96 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 190793.36756332792
Kp: 27.607533485353805
Kv: 21.949876219178925
Md[3]: 21369.32329678151
beta: 14743.321788707482
