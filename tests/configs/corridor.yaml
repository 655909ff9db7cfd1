# A tiny twin that comes back to the same places (a patrol back and forth between two stops: after
# 87 s it drives its first metres again, the same way) and
# whose reference images were surveyed along one line, as in a corridor: the loop-closure and
# planar-prior tests (tests/test_sfm_loops.py) build it.
source: twin
twin:
  seed: 3
  sessions: 1
  duration_s: 100.0
  robot: {walk: patrol, patrol: {waypoints: 2, pause_prob: 0.0}}
  world_overrides:
    reference_poses:
      - [1.5, 5.6, 1.25, -70]
      - [4.5, 5.6, 1.25, 110]
      - [7.5, 5.6, 1.25, -20]
      - [10.5, 5.6, 1.25, 160]
      - [13.5, 5.6, 1.25, -110]
