# The sweep's primary config. Run:  python experiments/sweep.py                 (small default sweep)
#                                   python experiments/sweep.py experiment=paper_tables
defaults:
  - generator: maze32
  - planner: elplan
  - backend: jax
  - experiment: default
  - _self_

# Which slice of the experiment this job runs; null = all (one job does everything).
n: null
chunk: null
# Records go here (relative paths are relative to where you launch), one Parquet file per slice.
out_dir: results/${experiment.name}
progress: true
# Print Tables II-IV when the run (or multirun) ends, and write them next to the records.
tables:
  print: true
  write: true
  bootstrap: 1000

hydra:
  job:
    chdir: false
  job_logging:
    root:
      level: WARNING   # the task planners log every search at INFO
  callbacks:
    tables:
      _target_: ppp_jax.sweep.TablesCallback
