# Human demonstrations from a local DexYCB copy (its real on-disk layout):
#   python -m bench.human data=dexycb data.dexycb_path=/path/to/dex-ycb
defaults:
  - synthetic
  - _self_
source: dexycb
dexycb_path: ???             # required: the DexYCB root (subject folders, calibration/)
dexycb_camera: null          # a camera serial; null: each sequence's master camera
