# The paper-scale campaign with the layers of `make -C pipelines paper` (the paper's Sec. III D).
campaign: paper.toml
name: paper
layer: D10_T3_M2
fluct_layer: D10_T15_M2
k_avg: 100
