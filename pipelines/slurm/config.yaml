# Snakemake profile for a Slurm cluster (snakemake-executor-plugin-slurm), used as
#
#   snakemake -s pipelines/Snakefile --profile pipelines/slurm --configfile pipelines/config/paper.yaml
#
# from a login node, inside tmux/screen (Snakemake submits and watches the jobs; it may be restarted: complete
# runs are kept and started ones resume from their checkpoints). Per-rule memory and time limits come from
# the Snakefile (computed from N and the number of taps of each run); site settings go below.
executor: slurm
# Slurm jobs queued or running at a time.
jobs: 200
# A simulate job that fails, is cancelled or hits its time limit is submitted again (with more time):
# tapas resumes the run from its last checkpoint, so no finished tap is lost.
retries: 3
# Jobs preempted or lost with their node are put back in the queue by Slurm itself (sbatch --requeue); with
# this flag the executor also leaves NODE_FAIL jobs to Slurm's requeue instead of submitting a second copy.
slurm-requeue: true
rerun-incomplete: true
keep-going: true
# Outputs written on a compute node can take a while to show on the login node's shared file system.
latency-wait: 60
printshellcmds: true
# The short per-run analysis stages (surface, stress, layers, voronoi, observables) of 5 runs per Slurm job.
group-components:
  - analysis=5
# Cores per Slurm job. Every stage is single-threaded; a group job runs its stages one after another (without
# this cap, Snakemake sums the cores of the stages that could run in parallel: 2 per run).
cores: 1
default-resources:
  mem_mb: 1000
  runtime: 30
  # Site settings, if the cluster needs them:
  # slurm_account: "my_account"
  # slurm_partition: "compute"
