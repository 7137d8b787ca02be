# best gains of point_gains.tune.yaml, trial 59 (cosim tune, 2026-12-15, version 0.1.0)
# use as: components.pos.parameters_file: pos.yaml
T1[1]: 87.28150913617964
T1[2]: 87.28150913617964
T1[3]: 87.28150913617964
T2[1]: 103.58796266144128
T2[2]: 103.58796266144128
T2[3]: 103.58796266144128
