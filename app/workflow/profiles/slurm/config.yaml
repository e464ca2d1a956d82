# Snakemake 7 profile for a Slurm cluster: every stage of every take is one
# sbatch job; snakemake runs on the submit host and watches the jobs finish
# through the shared file system. Used by `mocap batch ... --profile slurm`
# (see README.md here). For site options (partition, account, time limit)
# copy this folder, edit the sbatch line and pass `--profile COPY_FOLDER`.
cluster: "sbatch --parsable --job-name=mocap-{rule} --cpus-per-task={threads} --mem={resources.mem_mb} --output=logs/slurm/{rule}-%j.out"
jobs: 100
latency-wait: 60
max-jobs-per-second: 10
max-status-checks-per-second: 1
keep-going: true
rerun-incomplete: true
printshellcmds: true
