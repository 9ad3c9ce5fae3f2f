# A campaign of about a minute on 2 cores (smoke.toml), for the pipeline checks in .ci/.
campaign: smoke.toml
name: smoke
depth: 3
thickness: 3
fdepth: 2
fthickness: 6
k_avg: 3
