# Primary config of `python -m bench`. Pick an option of each group with group=option,
# e.g. `python -m bench embodiment=allegro_gen3 objects=seen scene.collision=hull`.
defaults:
  - embodiment: leap_ur5e
  - objects: unseen
  - scene: default
  - _self_

seed: 0

hydra:
  job:
    name: bench  # with `python -m bench` Hydra would call the job __main__
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  help:
    header: |
      bench: transferring human hand motion to dexterous robot hands.

      Until the evaluation harness lands, `python -m bench` runs a scene check: for the
      chosen embodiment and each object of the chosen object set it builds the table-top
      scene, holds the home pose for 2 s and prints one row per object.
    footer: |
      Examples:
        python -m bench embodiment=allegro_gen3 objects=seen
        python -m bench embodiment=shadow_ur10e scene.collision=hull

      Powered by Hydra (https://hydra.cc); use --hydra-help for Hydra's own flags.
