"""Hydra entry point of the sweeps (Tables II-IV of the paper).

    python experiments/sweep.py                                  # small default sweep, prints the tables
    python experiments/sweep.py experiment=paper_tables          # the paper's 1000 problems (multirun)
    python experiments/sweep.py -m n=3,4 chunk=0 hydra/launcher=joblib

See docs/sweeps.md. The work is done by ppp_jax.sweep.job / ppp_jax.experiment.run.
"""

import hydra
from omegaconf import DictConfig

from ppp_jax.sweep import job


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    job(cfg)


if __name__ == "__main__":
    main()
