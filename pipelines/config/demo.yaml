# The demo campaign with the layers of `make -C pipelines demo` (the Snakefile's defaults).
campaign: demo.toml
name: demo
layer: D5_T3_M2
fluct_layer: D3_T8_M2
k_avg: 4
