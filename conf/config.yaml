# Primary config of `python -m bench`: evaluate methods on the test splits and store the
# episode records. With no arguments (the main job): leap_ur5e, the four kinematic
# retargeters, both test splits, budget cpu. Examples:
#   python -m bench embodiment=shadow_ur10e method=position split=test_unseen
#   python -m bench +sweep=table_simulation          (3 embodiments x 6 methods x 2 splits x 3 seeds)
#   python -m bench +ablation=switching_step         (DexH2R's switching step 5..25)
defaults:
  - embodiment: leap_ur5e
  - data: synthetic
  - objects: all
  - scene: default
  - eval: default
  - budget: cpu
  - logger: none
  - retargeter@methods.position: position
  - retargeter@methods.vector: vector
  - retargeter@methods.dexpilot: dexpilot
  - retargeter@methods.geort: geort
  - policy@methods.dexh2r: dexh2r
  - policy@methods.vividex_sp: vividex_sp
  - variant: default
  - _self_

# A method (position, vector, dexpilot, geort, dexh2r, vividex_sp, or a plugin's name), a
# method set (kinematic, rl, all), or a list of them: method=[position,my_scaled_position].
method: kinematic
# test_seen, test_unseen, or test (both).
split: test
seed: 0
# Names the run in outputs/ and in the results; set by the sweep files.
sweep_name: main
# The results store (relative paths are taken from the checkout's root).
results_dir: results
# true: recompute cells already in the store (their files are replaced).
recompute: false
# true: recompute stored cells that were computed by other code (another code fingerprint)
# and not verified at this one; false reuses them and lists them as stale in the summary.
strict: false
# Film the first N episodes of every cell the job computes into <run folder>/videos/ (MP4,
# real time, headless; logged with logger=wandb). 0: none. Stored cells: python -m bench.replay.
videos: 0

hydra:
  job:
    name: bench  # with `python -m bench` Hydra would call the job __main__
    config:
      override_dirname:
        exclude_keys: [sweep, ablation, hydra.launcher.n_jobs, results_dir, logger, recompute, strict, videos]
  run:
    dir: outputs/${sweep_name}/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/${sweep_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${short_dirname:${hydra.job.override_dirname}}  # bench.cli.short_dirname
  callbacks:
    sweep_summary:
      _target_: bench.harness.sweep.SweepCallback
  help:
    header: |
      bench: transferring human hand motion to dexterous robot hands.

      `python -m bench` evaluates methods (kinematic retargeters and RL policies) on human
      demonstrations in simulation, scores SR_grasp, SR_follow, E_p and E_r per episode, stores
      the records under results/ and prints a summary table. Finished cells are reused.
    footer: |
      Examples:
        python -m bench                                   # the main job (LEAP, kinematic methods)
        python -m bench embodiment=allegro_gen3 method=position split=test_seen seed=1
        python -m bench +sweep=table_simulation           # the paper's simulation table
        python -m bench +sweep=table_simulation budget=smoke hydra.launcher.n_jobs=1
        python -m bench +ablation=switching_step
        python -m bench.tables                            # LaTeX tables from the store

      Powered by Hydra (https://hydra.cc); use --hydra-help for Hydra's own flags.
