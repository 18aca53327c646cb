# Software of every rule: the critic-landscape package of this repository with its workflow
# extra. Used only with `snakemake --software-deployment-method conda`; otherwise the rules run
# in the current environment (pip install -e ".[workflow]").
channels:
  - conda-forge
dependencies:
  - python>=3.10
  - pip
  - pip:
      - -e ../..[workflow]
