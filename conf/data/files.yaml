# Your own demonstrations: a folder of recordings (hand keypoints + object poses, one .npz
# each, with a sidecar JSON; docs/human_data.md, "Your own demonstrations"):
#   python -m bench data=files data.files_path=/path/to/recordings
defaults:
  - synthetic
  - _self_
source: files
files_path: ???              # required: the folder of .npz recordings
