"""Hydra entry point of the sweeps (Tables II-IV of the paper).

    python experiments/sweep.py                                  # small default sweep, prints the tables
    python experiments/sweep.py experiment=paper_tables          # the paper's 1000 problems (multirun)
    python experiments/sweep.py -m n=3,4 chunk=0 hydra/launcher=joblib

See docs/sweeps.md. The work is done by ppp_jax.sweep.job / ppp_jax.experiment.run. Exit codes
(docs/cli.md): 0 done, 2 a bad setting (one line naming the key, before any job runs), 3 the
records hold error rows (unless experiment.allow_errors=true).
"""

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from ppp_jax.sweep import check_command_line, job

CONF = Path(__file__).resolve().parent.parent / "conf"


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    job(cfg)


if __name__ == "__main__":
    problem = check_command_line(sys.argv[1:], CONF)
    if problem:
        print(f"ppp-jax sweep: error: {problem}", file=sys.stderr)
        sys.exit(2)
    main()
