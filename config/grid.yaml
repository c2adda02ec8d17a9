# Where `traj-gen run` runs its tasks (docs/grids.md). One task = one (experiment, seed) ladder:
# a single-threaded process of 0.3-2 GB; the solver's BLAS runs single-threaded in every worker.
local:
  workers: null              # worker processes of the embedded LocalCluster; null = one per core
  dashboard_address: ":8787" # taken: Dask picks a free port and the progress line says which
slurm:                       # `traj-gen run ... --cluster slurm --jobs K` (dask-jobqueue)
  queue: null                # partition (#SBATCH -p); null = the cluster's default
  account: null              # #SBATCH -A; null = none
  cores: 4                   # per job: that many single-thread worker processes
  memory: "8GB"              # per job (2 GB per worker is enough for the biped at N = 150)
  walltime: "08:00:00"       # per job; a plan can take an hour at N = 150
  job_extra_directives: []   # more #SBATCH lines, e.g. ["--constraint=intel"]
  python: null               # null = this interpreter: the venv must be on a shared filesystem
  local_directory: null      # worker scratch; null = the job's working directory
  log_directory: "dask-logs" # SLURM's stdout/stderr of every job
  interface: null            # network interface the scheduler and workers talk on, e.g. ib0;
                             # null = the host's default address (must reach the compute nodes)
