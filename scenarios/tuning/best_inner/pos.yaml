# best gains of point_gains_inner.tune.yaml, trial 130 (cosim tune, version 0.1.0)
# use as: components.pos.parameters_file: pos.yaml
T1[1]: 0.18518932642942798
T1[2]: 0.18518932642942798
T1[3]: 0.18518932642942798
T2[1]: 25.815146802232746
T2[2]: 25.815146802232746
T2[3]: 25.815146802232746
k: 3.3807216181125908
