# Workflow profile, read by Snakemake for every run of pipelines/Snakefile (also with --profile slurm).
# A job is re-run when an output is missing or older than its inputs, its params or its set of inputs
# changed: not when only a rule's command text changed. So editing the Snakefile never re-simulates a
# stored run, and Make and Snakemake agree on what is up to date (the Makefile goes by file times only).
rerun-triggers: [mtime, params, input, software-env]
