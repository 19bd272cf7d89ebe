"""The human hand's 21 keypoints (MANO/DexYCB order), shared by the embodiments and the human data.

Order: wrist; thumb CMC, MCP, IP, tip; then index, middle, ring and little finger: MCP, PIP,
DIP, tip. A ground-floor module, so that an embodiment can name the keypoints its fingers map
to without importing the human-data layer above it.
"""

from __future__ import annotations

NUM_KEYPOINTS = 21
WRIST = 0
FINGERTIPS = (4, 8, 12, 16, 20)
"""Thumb, index, middle, ring, little fingertips."""
FINGER_MIDDLES = (2, 6, 10, 14, 18)
"""The second keypoint per finger used by position retargeting: thumb MCP, then the PIPs."""
