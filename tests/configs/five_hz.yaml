# A tiny twin whose camera takes 5 images a second, one per gateway POST (twin.camera_hz: 5): SfM
# maps the 1-Hz keyframes, and every other image is interpolated (tests/test_sfm_full_rate.py).
# 40 s, because the walk must pass enough surveyed reference images for the alignment: at 20 s
# only 4 registered and the fit missed align.max_error_m (RMSE 0.33 m); 30 s aligned, at that edge.
source: twin
twin:
  seed: 3
  sessions: 1
  duration_s: 40.0
  camera_hz: 5.0
