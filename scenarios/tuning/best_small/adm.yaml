# best gains of point_gains.small.tune.yaml, trial 3 (cosim tune, 2026-12-15, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 156835.55526581712
Kp: 21.46686328976765
Kv: 0.9552047456995568
Md[3]: 2907.854678330314
beta: 55314.360382964274
