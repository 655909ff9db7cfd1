# Snakemake profile for one machine: `snakemake --profile profiles/local` (docs/scaling.md).
# Every rule declares its threads and resources (mem_mb, runtime), so the scheduler packs the jobs
# onto the cores and memory given here without oversubscribing either.
cores: all
resources:
  mem_mb: 16000
rerun-incomplete: true
show-failed-logs: true
printshellcmds: true
