# The paper-scale campaign with the layers of `make -C pipelines paper` (the paper's Sec. III D).
campaign: paper.toml
name: paper
depth: 10
thickness: 3
fdepth: 10
fthickness: 15
k_avg: 100
