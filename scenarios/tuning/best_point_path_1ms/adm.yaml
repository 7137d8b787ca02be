# best gains of point_path_gains_1ms.tune.yaml, trial 44 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 357709.8412042804
Kp: 43.97159195320896
Kv: 13.59356600740702
Md[3]: 27376.788415365056
beta: 6006.018665792961
