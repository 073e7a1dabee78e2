"""A dask cluster of SLURM jobs for `phantom-eos recompute RUN --scheduler ADDRESS`: run on the login node
and leave it running (needs `pip install dask-jobqueue`)."""
from dask_jobqueue import SLURMCluster


def make_cluster(account: str = "myproject", **scheduler_options) -> SLURMCluster:
    """Single-core workers, one SLURM job each; phantom-eos runs one dump per worker."""
    return SLURMCluster(cores=1, processes=1, memory="4GB", walltime="02:00:00",
                        job_extra_directives=[f"--account={account}"], worker_extra_args=["--nthreads", "1"],
                        scheduler_options=scheduler_options)


if __name__ == "__main__":
    cluster = make_cluster()
    cluster.scale(jobs=32)  # 32 workers as SLURM jobs
    print(cluster.scheduler_address)  # give it to phantom-eos: --scheduler tcp://...
    input("press Enter to stop the cluster")
