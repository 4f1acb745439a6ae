# Snakemake profile: the study on a SLURM cluster, one SLURM job per Snakemake job, submitted by
# the SLURM executor plugin (snakemake-executor-plugin-slurm, pinned in environment.txt).
#
#   snakemake --profile workflow/profiles/slurm                 # the study (config.yaml)
#   make reproduce PROFILE=slurm                                # the same, after `make setup`
#   snakemake --profile workflow/profiles/slurm --configfile tests/smoke.yaml   # 1 h of logs
#
# Run it from the repository on a login node; the repository, its .venv and the results root must
# be on a file system that the compute nodes share (the jobs call the venv's python). Each rule
# asks for its threads (sbatch --cpus-per-task), mem_mb (--mem) and runtime in minutes (-t): see
# `resources:` in workflow/rules/*.smk, and docs/slurm.md for how to change them here.
executor: slurm
# At most this many SLURM jobs queued or running at once (the default study is 32 jobs, few of
# them ready at a time).
jobs: 20
# Job states come from squeue (works without SLURM accounting); a cluster with accounting
# (slurmdbd) may use sacct instead.
slurm-status-command: squeue
# Submit without -A; for a cluster that bills an account set `slurm_account` under
# default-resources below and remove this line.
slurm-no-account: true
# Outputs written on a compute node may show up late on the login node's view of a shared FS.
latency-wait: 60
# Defaults for a rule that names none (every PPLC rule names its own mem_mb and runtime).
default-resources:
  mem_mb: 1000
  runtime: 30
  # slurm_partition: "<partition>"   # else the cluster's default partition
  # slurm_account: "<account>"
# Rerun a job whose outputs a killed or preempted job left half-written.
rerun-incomplete: true
