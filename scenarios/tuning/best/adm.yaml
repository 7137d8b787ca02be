# best gains of point_gains.tune.yaml, trial 36 (cosim tune, 2026-12-15, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 222768.2866781986
Kp: 208.38912395149706
Kv: 7.822337520289001
Md[3]: 38441.073235512435
beta: 55530.730973686994
