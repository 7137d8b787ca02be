# best gains of point_gains_usde.tune.yaml, trial 63 (cosim tune, version 0.1.0)
# use as: components.pos.parameters_file: pos.yaml
k: 0.9299803635374522
