# The demo campaign with the layers of `make -C pipelines demo` (the Snakefile's defaults).
campaign: demo.toml
name: demo
depth: 5
thickness: 3
fdepth: 3
fthickness: 8
k_avg: 4
