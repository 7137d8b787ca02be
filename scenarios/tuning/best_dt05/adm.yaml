# best gains of point_gains_dt05.tune.yaml, trial 1 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 301027.9601353187
Kp: 26.933231478474088
Kv: 15.726146940195049
Md[3]: 2413.448117161578
beta: 43608.77297898048
