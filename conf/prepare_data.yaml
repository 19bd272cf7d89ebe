# Primary config of `python -m bench.human`: generate (or load), filter, split and augment
# the human demonstrations for one embodiment, print a summary and draw the data
# distribution figure. E.g. `python -m bench.human embodiment=shadow_ur10e data.augment=false`.
defaults:
  - embodiment: leap_ur5e
  - data: synthetic
  - objects: all
  - _self_

hydra:
  job:
    name: bench_data
  run:
    dir: outputs/data/${now:%Y-%m-%d}/${now:%H-%M-%S}
