# A tiny twin whose camera takes 5 images a second, one per gateway POST (twin.camera_hz: 5): SfM
# maps the 1-Hz keyframes, and every other image is interpolated (tests/test_sfm_full_rate.py).
source: twin
twin:
  seed: 3
  sessions: 1
  duration_s: 40.0
  camera_hz: 5.0
