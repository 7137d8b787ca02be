# best gains of point_gains.small.tune.yaml, trial 0 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 67327.19111624137
Kp: 33.416344762279365
Kv: 6.340974927811793
Md[3]: 3704.7982789006032
beta: 86920.99351768638
