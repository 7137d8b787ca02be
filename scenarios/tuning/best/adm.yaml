# best gains of point_gains.tune.yaml, trial 59 (cosim tune, 2026-12-15, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 78405.23380942136
Kp: 34.401258539952266
Kv: 3.076186971287733
Md[3]: 28657.76815738234
beta: 162550.60968094136
