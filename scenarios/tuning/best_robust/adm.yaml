# best gains of point_gains_robust.tune.yaml, trial 133 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 329172.55646769516
Kp: 128.38958404208256
Kv: 32.495526652221635
Md[3]: 13396.407048244006
beta: 58635.56279613201
