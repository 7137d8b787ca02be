# best gains of point_gains.tune.yaml, trial 127 (cosim tune, version 0.1.0)
# use as: components.adm.parameters_file: adm.yaml
Bd[3]: 280868.1157824002
Kp: 60.94566334999804
Kv: 12.272856581329755
Md[3]: 9535.27537195072
beta: 37346.03212490418
