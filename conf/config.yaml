# The sweep's primary config. Run:  python experiments/sweep.py                 (small default sweep)
#                                   python experiments/sweep.py experiment=paper_tables
# Every key and its default is typed once: the shared ones in ppp_jax/configs.py (SweepConf, stored
# as base_config), each world's groups in its schema module (ppp_jax/pushing_conf.py,
# ppp_jax/tabletop/conf.py), which its YAML files name; a misspelt key or a wrong type is an error
# naming the key, and the ranges are checked before any job runs. Keys at the top: n, chunk (the slice this job runs; null = all), out_dir (records, one
# Parquet file per slice; default results/<experiment.name>), progress, resume (check | redo-corrupt |
# redo-errors) and tables (print, write, bootstrap: Tables II-IV when the run ends).
defaults:
  - base_config
  - generator: maze32
  - planner: elplan
  - backend: auto
  - experiment: default
  - _self_

hydra:
  job:
    chdir: false
  job_logging:
    root:
      level: WARNING   # the task planners log every search at INFO
  callbacks:
    tables:
      _target_: ppp_jax.sweep.TablesCallback
