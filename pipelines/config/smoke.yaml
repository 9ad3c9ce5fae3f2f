# A campaign of about a minute on 2 cores (smoke.toml), for the pipeline checks in .ci/.
campaign: smoke.toml
name: smoke
layer: D3_T3_M2
fluct_layer: D2_T6_M2
k_avg: 3
